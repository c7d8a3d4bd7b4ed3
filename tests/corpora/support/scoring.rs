//! Scoring of a corpus run: one outcome per set, classified, and the per-effect table the README shows.
//!
//! An effect set is *named* when the concealed effect is the chosen explanation, part of a chosen pair, or inside an
//! alternative of an "A or B" verdict; *wrong* when an explanation was claimed alone (no ambiguity) that does not
//! contain it; *wrong_in_ambiguity* when an "A or B" answer leaves it out; *missed* when nothing was claimed. A control
//! is *clean* when nothing was claimed. A set whose job failed is *failed*.

use std::time::Instant;

use boresim::documents::recordings::FileResolver;
use boresim::documents::{JobDocument, JobResultDoc, to_spec};
use boresim::jobs;
use boresim::physics::{NeverCancel, NoProgress};
use serde_json::Value;

/// Run one corpus set's `reconcile` job document through the job path (`to_spec` → `jobs::run` → the result
/// document) with its files from `files`, and read the outcome off the result: chosen, alternatives, skipped records,
/// verdict, or the error. `truth` is the set's description for the table; `started` when the set's work began.
pub fn run_job(
    effect: Option<String>,
    seed: u64,
    truth: String,
    job: Value,
    files: &dyn FileResolver,
    started: Instant,
) -> Outcome {
    let outcome = |chosen, alternatives, skipped, verdict, error| Outcome {
        effect: effect.clone(),
        seed,
        chosen,
        alternatives,
        skipped,
        seconds: started.elapsed().as_secs_f64(),
        truth: truth.clone(),
        verdict,
        error,
    };
    let doc: JobDocument = serde_json::from_value(job).expect("job document");
    let result = to_spec(&doc, files)
        .map_err(|e| format!("{} ({})", e.reason, e.pointer))
        .and_then(|spec| jobs::run(&spec, &NoProgress, &NeverCancel).map_err(|e| e.to_string()));
    match result {
        Err(e) => outcome(Vec::new(), Vec::new(), 0, String::new(), Some(e)),
        Ok(out) => {
            let v: Value = serde_json::to_value(JobResultDoc::from(&out)).unwrap();
            // BORESIM_CORPUS_DUMP=<dir>: keep every set's result document for inspection (development only)
            if let Ok(dir) = std::env::var("BORESIM_CORPUS_DUMP") {
                let name = format!("{}-{seed}.json", effect.as_deref().unwrap_or("control"));
                let _ = std::fs::create_dir_all(&dir);
                let _ = std::fs::write(std::path::Path::new(&dir).join(name), serde_json::to_vec_pretty(&v).unwrap());
            }
            let names = |x: &Value| -> Vec<String> {
                x.as_array().into_iter().flatten().filter_map(|c| c.as_str().map(str::to_string)).collect()
            };
            let chosen = names(&v["chosen"]);
            let alternatives = v["ambiguous_with"].as_array().into_iter().flatten().map(names).collect();
            let skipped = v["skipped"].as_array().map_or(0, Vec::len);
            outcome(chosen, alternatives, skipped, v["verdict"].as_str().unwrap_or_default().to_string(), None)
        }
    }
}

/// One set's outcome.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub effect: Option<String>,
    pub seed: u64,
    pub chosen: Vec<String>,
    pub alternatives: Vec<Vec<String>>,
    pub skipped: usize,
    pub seconds: f64,
    pub truth: String,
    pub verdict: String,
    pub error: Option<String>,
}

impl Outcome {
    pub fn contains(&self, e: &str) -> bool {
        self.chosen.iter().any(|c| c == e) || self.alternatives.iter().any(|a| a.iter().any(|c| c == e))
    }

    /// `named`, `wrong`, `missed` for effect sets; `clean` / `claimed` for controls.
    pub fn class(&self) -> &'static str {
        match (self.effect.as_deref(), &self.error) {
            (_, Some(_)) => "failed",
            (None, _) if self.chosen.is_empty() => "clean",
            (None, _) => "claimed",
            (Some(e), _) if self.contains(e) => "named",
            (Some(_), _) if self.chosen.is_empty() => "missed",
            (Some(_), _) if self.alternatives.is_empty() => "wrong",
            (Some(_), _) => "wrong_in_ambiguity",
        }
    }
}

/// Print the per-effect table and return (named rate, wrong-alone count, clean rate).
pub fn table(outcomes: &[Outcome], effects: &[&str]) -> (f64, usize, f64) {
    for o in outcomes {
        println!(
            "  {:<28} seed {:<4} {:<18} chosen {:<40} or {:<40} skipped {} {:>6.1} s  truth: {}{}",
            o.effect.as_deref().unwrap_or("control"),
            o.seed,
            o.class(),
            format!("{:?}", o.chosen),
            format!("{:?}", o.alternatives),
            o.skipped,
            o.seconds,
            o.truth,
            o.error.as_ref().map_or(String::new(), |e| format!("  ERROR {e}"))
        );
    }
    println!("| concealed effect | sets | named | wrong (alone) | missed |");
    println!("|---|---|---|---|---|");
    let (mut named, mut sets, mut wrong) = (0, 0, 0);
    for e in effects {
        let mine: Vec<&Outcome> = outcomes.iter().filter(|o| o.effect.as_deref() == Some(*e)).collect();
        let n = mine.iter().filter(|o| o.class() == "named").count();
        let w = mine.iter().filter(|o| o.class() == "wrong").count();
        let m = mine.len() - n - w;
        println!("| {e} | {} | {n} | {w} | {m} |", mine.len());
        named += n;
        wrong += w;
        sets += mine.len();
    }
    let controls: Vec<&Outcome> = outcomes.iter().filter(|o| o.effect.is_none()).collect();
    let clean = controls.iter().filter(|o| o.class() == "clean").count();
    println!(
        "| control (no missing physics) | {} | {clean} clean | {} claimed | — |",
        controls.len(),
        controls.len() - clean
    );
    let named_rate = named as f64 / sets.max(1) as f64;
    let clean_rate = clean as f64 / controls.len().max(1) as f64;
    println!(
        "named {named}/{sets} = {:.1} %, wrong alone {wrong}, controls clean {clean}/{} = {:.1} %",
        100.0 * named_rate,
        controls.len(),
        100.0 * clean_rate
    );
    (named_rate, wrong, clean_rate)
}
