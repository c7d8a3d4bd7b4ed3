//! The `boresim` command line: run a job document locally (`run`), serve the HTTP API (`serve`), work on a shared
//! PostgreSQL queue (`worker`), or print the OpenAPI document (`openapi`).
//!
//! Documents go through the service's own path: the same JSON parser (shape errors as JSON pointers), the same
//! `to_spec` validation and the same finite guard on results. Exit codes: 0 success; 1 the computation or the I/O
//! failed (or a result held a non-finite number); 2 the input document is invalid (the field is named); 64 the
//! command line itself is wrong (sysexits' EX_USAGE; clap's own code 2 would be taken for a bad document).

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};

use boresim::documents::recordings::DirResolver;
use boresim::documents::{JobDocument, JobResultDoc, job_error_pointer, to_spec};
use boresim::jobs;
use boresim::physics::{NeverCancel, Progress};
use boresim::service::config::{ServeArgs, WorkerCmdArgs, init_logging};
use boresim::service::server;

#[derive(Parser)]
#[command(
    name = "boresim",
    version,
    about = "Boring-bar dynamics: modal analysis, impact dampers, chatter stability",
    after_help = "Exit codes: 0 success; 1 computation or I/O failed; 2 invalid input document (the field is named \
                  as a JSON pointer); 64 invalid command line."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a job document (`{"kind": "modal", ...}`) locally and print its JSON result (or an export of it).
    Run {
        /// The job document (JSON); `-` reads standard input.
        job: PathBuf,
        /// Write the result here instead of standard output.
        #[arg(long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        output: OutputArgs,
        /// Hide the progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Analyse a recording-set manifest (hammer tests, free decays, cutting records); files resolve relative to it.
    Analyze {
        manifest: PathBuf,
        #[arg(long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        output: OutputArgs,
        #[arg(long)]
        quiet: bool,
    },
    /// Safe depth of cut at a spindle speed (the `POST /v1/safe-depth` request document); runs the impact-damper
    /// sweep locally when a damper is given.
    SafeDepth {
        /// The request document (JSON); `-` reads standard input.
        request: PathBuf,
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long)]
        quiet: bool,
    },
    /// Reconcile simulation with measurements: run a `reconcile` job document, write the result JSON and the
    /// before/after SVG plots, print the verdict.
    Reconcile {
        /// The `reconcile` job document (JSON); recording files resolve relative to it.
        job: PathBuf,
        /// Write the result JSON here (default: standard output is left for the verdict; no JSON written).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Write every plot as `<name>.svg` into this directory (created if missing).
        #[arg(long)]
        plots_dir: Option<PathBuf>,
        /// Hide the progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Serve the HTTP API (embedded SQLite under --data-dir by default; PostgreSQL with --database).
    Serve(Box<ServeArgs>),
    /// Compute jobs from a shared PostgreSQL queue (scale-out beside `serve`).
    Worker(Box<WorkerCmdArgs>),
    /// Print the OpenAPI document (`boresim openapi > openapi/openapi.json` regenerates the committed copy).
    Openapi,
    /// Exit 0 if the server at URL answers 200 (container health checks; no curl needed in the image). Without
    /// --url it checks `/healthz` at the address the server listens on (`BORESIM_ADDR`, an unspecified host such
    /// as 0.0.0.0 read as this machine), else at 127.0.0.1:8080.
    Healthcheck {
        #[arg(long)]
        url: Option<String>,
    },
}

/// What `run` and `analyze` write besides (or instead of) the JSON result.
#[derive(clap::Args, Debug, Default)]
struct OutputArgs {
    /// The result's format: the JSON document, one CSV table of it (`--table`), CutPro `.frf` or UFF 58 of its FRF.
    #[arg(long, value_enum, default_value = "json")]
    format: OutFormat,
    /// The CSV table (`--format csv`; default the result's first). An unknown name lists the tables.
    #[arg(long)]
    table: Option<String>,
    /// Write every plot of the result as `<name>.svg` into this directory (created if missing).
    #[arg(long)]
    plots_dir: Option<PathBuf>,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
enum OutFormat {
    #[default]
    Json,
    Csv,
    Frf,
    Uff58,
}

impl OutFormat {
    fn export(self) -> boresim::render::ExportFormat {
        use boresim::render::ExportFormat as F;
        match self {
            OutFormat::Json => F::Json,
            OutFormat::Csv => F::Csv,
            OutFormat::Frf => F::CutproFrf,
            OutFormat::Uff58 => F::Uff58,
        }
    }
}

/// Write every plot of a result into `dir`; returns how many.
fn write_plots(doc: &JobResultDoc, dir: &std::path::Path) -> anyhow::Result<usize> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let plots = boresim::render::all_plots(doc).context("drawing the plots")?;
    for (name, svg) in &plots {
        let file = dir.join(format!("{name}.svg"));
        std::fs::write(&file, svg).with_context(|| format!("writing {}", file.display()))?;
    }
    Ok(plots.len())
}

/// Exit code for invalid input (the job document), as documented in the README.
const EXIT_BAD_INPUT: u8 = 2;
/// Exit code for an invalid command line (sysexits' EX_USAGE), distinct from [`EXIT_BAD_INPUT`].
const EXIT_USAGE: u8 = 64;

struct Bar(indicatif::ProgressBar);
impl Progress for Bar {
    fn report(&self, fraction: f64) {
        self.0.set_position((fraction.clamp(0.0, 1.0) * 1000.0) as u64);
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        // --help and --version are not errors (exit 0); a wrong command line is EX_USAGE, not a bad document
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { ExitCode::from(EXIT_USAGE) } else { ExitCode::SUCCESS };
        }
    };
    match cli.command {
        Command::Run { job, out, output, quiet } => match run(&job, out.as_ref(), &output, quiet) {
            Ok(code) => code,
            Err(e) => {
                eprintln!("error: {e:#}");
                ExitCode::FAILURE
            }
        },
        Command::Analyze { manifest, out, output, quiet } => match analyze(&manifest, out.as_ref(), &output, quiet) {
            Ok(code) => code,
            Err(e) => {
                eprintln!("error: {e:#}");
                ExitCode::FAILURE
            }
        },
        Command::Reconcile { job, out, plots_dir, quiet } => {
            match reconcile(&job, out.as_ref(), plots_dir.as_ref(), quiet) {
                Ok(code) => code,
                Err(e) => {
                    eprintln!("error: {e:#}");
                    ExitCode::FAILURE
                }
            }
        }
        Command::SafeDepth { request, out, quiet } => match safe_depth(&request, out.as_ref(), quiet) {
            Ok(code) => code,
            Err(e) => {
                eprintln!("error: {e:#}");
                ExitCode::FAILURE
            }
        },
        Command::Serve(args) => report(serve(*args)),
        Command::Worker(args) => report(worker(*args)),
        Command::Openapi => {
            print!("{}", boresim::service::openapi::document_json());
            ExitCode::SUCCESS
        }
        Command::Healthcheck { url } => {
            let url = url.unwrap_or_else(|| {
                boresim::service::config::healthz_url(std::env::var("BORESIM_ADDR").ok().as_deref())
            });
            report(healthcheck(&url))
        }
    }
}

/// A minimal HTTP/1.0 GET over std's TCP (plain http only), so that a distroless or `FROM scratch` image can
/// check itself.
fn healthcheck(url: &str) -> anyhow::Result<()> {
    use std::io::Read;
    use std::net::ToSocketAddrs;
    let rest = url.strip_prefix("http://").context("only http:// URLs are supported")?;
    let (host, path) = rest.split_once('/').map_or((rest, "/".to_owned()), |(h, p)| (h, format!("/{p}")));
    let addr = host.to_socket_addrs().context("resolving the address")?.next().context("no address")?;
    let timeout = std::time::Duration::from_secs(3);
    let mut stream = std::net::TcpStream::connect_timeout(&addr, timeout).context("connecting")?;
    stream.set_read_timeout(Some(timeout))?;
    write!(stream, "GET {path} HTTP/1.0\r\nHost: {host}\r\n\r\n")?;
    let mut head = [0u8; 12];
    stream.read_exact(&mut head).context("reading the answer")?;
    let status = String::from_utf8_lossy(&head[9..12]).into_owned();
    anyhow::ensure!(status == "200", "{url} answered {status}");
    Ok(())
}

fn report(r: anyhow::Result<()>) -> ExitCode {
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread().enable_all().thread_name("boresim-io").build().context("tokio runtime")
}

fn serve(args: ServeArgs) -> anyhow::Result<()> {
    init_logging(args.log_format);
    runtime()?.block_on(async move {
        let server = server::spawn(args).await.context("starting the server")?;
        // the first line on standard output names the address (scripts and tests read it; port 0 picks one)
        println!("boresim listening on http://{}", server.addr);
        std::io::stdout().flush().ok();
        server.run_until(server::shutdown_signal()).await.context("serving")
    })
}

fn worker(args: WorkerCmdArgs) -> anyhow::Result<()> {
    init_logging(args.log_format);
    runtime()?.block_on(server::run_worker(args, server::shutdown_signal())).context("worker")
}

fn read_input(path: &PathBuf) -> anyhow::Result<String> {
    if path.as_os_str() == "-" {
        std::io::read_to_string(std::io::stdin()).context("reading standard input")
    } else {
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))
    }
}

fn progress_bar(quiet: bool, message: &'static str) -> anyhow::Result<indicatif::ProgressBar> {
    let bar = indicatif::ProgressBar::new(1000);
    if quiet {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    } else {
        bar.set_style(
            indicatif::ProgressStyle::with_template("{spinner} {msg} [{bar:40}] {percent}% ({elapsed}, eta {eta})")
                .context("progress template")?,
        );
        bar.set_message(message);
    }
    Ok(bar)
}

fn write_output(out: Option<&PathBuf>, json: String) -> anyhow::Result<()> {
    match out {
        Some(p) => std::fs::write(p, json + "\n").with_context(|| format!("writing {}", p.display())),
        None => {
            let mut stdout = std::io::stdout().lock();
            writeln!(stdout, "{json}").context("writing standard output")
        }
    }
}

fn safe_depth(path: &PathBuf, out: Option<&PathBuf>, quiet: bool) -> anyhow::Result<ExitCode> {
    use boresim::documents::stability::{SafeDepthRequestDoc, SafeDepthResultDoc};
    let text = read_input(path)?;
    let doc: SafeDepthRequestDoc = match parse_doc(&text, path, "request") {
        Ok(d) => d,
        Err(code) => return Ok(code),
    };
    let (job, query) = match doc.to_job(None) {
        Ok(j) => j,
        Err(e) => {
            eprintln!("error: {}: {} ({})", path.display(), e.reason, e.pointer);
            return Ok(ExitCode::from(EXIT_BAD_INPUT));
        }
    };
    let confidence = match doc.confidence() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {}: {} ({})", path.display(), e.reason, e.pointer);
            return Ok(ExitCode::from(EXIT_BAD_INPUT));
        }
    };
    let bar = progress_bar(quiet, "safe depth")?;
    let result = boresim::jobs::stability::safe_depth(&job, &query, &Bar(bar.clone()), &NeverCancel).and_then(|r| {
        let cl = confidence
            .as_ref()
            .map(|c| boresim::jobs::stability::confident_limit(&job, query.spindle_speed_rpm, c))
            .transpose()?;
        Ok((r, cl))
    });
    bar.finish_and_clear();
    match result {
        Ok(((sd, (modes, zeta)), cl)) => {
            let mut doc = SafeDepthResultDoc::new(&sd, &modes, zeta);
            if let Some(cl) = &cl {
                doc = doc.with_confidence(cl);
            }
            finite_or_fail(&doc)?;
            let json = serde_json::to_string_pretty(&doc).context("serialising the result")?;
            write_output(out, json)?;
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => {
            if let Some(p) = job_error_pointer(&e) {
                eprintln!("error: {}: {} ({})", path.display(), p.reason, p.pointer);
                return Ok(ExitCode::from(EXIT_BAD_INPUT));
            }
            Err(e).context("safe depth failed")
        }
    }
}

/// Parse a document as the service does ([`boresim::service::extract::parse_json`]): a shape error names its field
/// as a JSON pointer, broken JSON its line and column; `Err` is the exit code after the message.
fn parse_doc<T: serde::de::DeserializeOwned + serde::Serialize>(
    text: &str,
    path: &std::path::Path,
    what: &str,
) -> Result<T, ExitCode> {
    use boresim::service::problem::ApiError;
    boresim::service::extract::parse_json::<T>(text.as_bytes()).map_err(|e| {
        match &e {
            ApiError::Invalid { errors, .. } if !errors.is_empty() => {
                for f in errors {
                    let at = f.pointer.as_deref().or(f.parameter.as_deref()).filter(|a| !a.is_empty());
                    let at = at.unwrap_or("the whole document");
                    eprintln!("error: {}: invalid {what}: {} ({at})", path.display(), f.reason);
                }
            }
            other => eprintln!("error: {}: invalid {what}: {other}", path.display()),
        }
        ExitCode::from(EXIT_BAD_INPUT)
    })
}

/// The service's finite guard on a result: a non-finite number is a failure naming where it is, never written.
fn finite_or_fail<T: serde::Serialize>(doc: &T) -> anyhow::Result<()> {
    match boresim::service::finite::first_non_finite(doc) {
        Some(pointer) => {
            anyhow::bail!("the solver produced a non-finite value at {pointer} of the result; no result is written")
        }
        None => Ok(()),
    }
}

fn run(path: &PathBuf, out: Option<&PathBuf>, opts: &OutputArgs, quiet: bool) -> anyhow::Result<ExitCode> {
    let text = read_input(path)?;
    run_text(&text, path, out, opts, quiet)
}

/// Run a job document's text; recording files resolve relative to `path`'s directory.
fn run_text(
    text: &str,
    path: &std::path::Path,
    out: Option<&PathBuf>,
    opts: &OutputArgs,
    quiet: bool,
) -> anyhow::Result<ExitCode> {
    if opts.table.is_some() && opts.format != OutFormat::Csv {
        eprintln!("error: --table applies to --format csv only");
        return Ok(ExitCode::from(EXIT_USAGE));
    }
    let output = match run_doc(text, path, quiet, None)? {
        Ok(o) => o,
        Err(code) => return Ok(code),
    };
    let doc = JobResultDoc::from(&output);
    finite_or_fail(&doc)?;
    if let Some(dir) = &opts.plots_dir {
        let n = write_plots(&doc, dir)?;
        if !quiet {
            eprintln!("{n} plots written to {}", dir.display());
        }
    }
    let text = if opts.format == OutFormat::Json {
        serde_json::to_string_pretty(&doc).context("serialising the result")?
    } else {
        let e = match boresim::render::export(&doc, opts.format.export(), opts.table.as_deref()) {
            Ok(e) => e,
            Err(e) => {
                eprintln!("error: {e}");
                return Ok(ExitCode::from(EXIT_USAGE));
            }
        };
        if opts.format == OutFormat::Uff58 {
            // binary (58b): written as it is, never through a text conversion
            match out {
                Some(p) => std::fs::write(p, &e.bytes).with_context(|| format!("writing {}", p.display()))?,
                None => std::io::stdout().lock().write_all(&e.bytes).context("writing standard output")?,
            }
            return Ok(ExitCode::SUCCESS);
        }
        String::from_utf8(e.bytes).context("the export is not text")?.trim_end().to_owned()
    };
    write_output(out, text)?;
    Ok(ExitCode::SUCCESS)
}

/// Parse, validate and run a job document; `Err(code)` when the input was bad (reported on standard error).
fn run_doc(
    text: &str,
    path: &std::path::Path,
    quiet: bool,
    want_kind: Option<&str>,
) -> anyhow::Result<Result<jobs::JobOutput, ExitCode>> {
    let doc: JobDocument = match parse_doc(text, path, "job document") {
        Ok(d) => d,
        Err(code) => return Ok(Err(code)),
    };
    let base = path
        .parent()
        .map(|p| p.to_path_buf())
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or_else(|| PathBuf::from("."));
    let spec = match to_spec(&doc, &DirResolver(base)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {}: {} ({})", path.display(), e.reason, e.pointer);
            return Ok(Err(ExitCode::from(EXIT_BAD_INPUT)));
        }
    };
    if let Some(kind) = want_kind.filter(|k| *k != spec.kind()) {
        eprintln!("error: {}: a {} job, not {kind} (use `boresim run`)", path.display(), spec.kind());
        return Ok(Err(ExitCode::from(EXIT_BAD_INPUT)));
    }
    let bar = progress_bar(quiet, spec.kind())?;
    let result = jobs::run(&spec, &Bar(bar.clone()), &NeverCancel);
    bar.finish_and_clear();
    match result {
        Ok(o) => Ok(Ok(o)),
        Err(e) => {
            if let Some(p) = job_error_pointer(&e) {
                eprintln!("error: {}: {} ({})", path.display(), p.reason, p.pointer);
                return Ok(Err(ExitCode::from(EXIT_BAD_INPUT)));
            }
            Err(e).context("job failed")
        }
    }
}

/// `boresim reconcile JOB.json [--out result.json] [--plots-dir DIR]`: the verdict on standard output.
fn reconcile(
    path: &PathBuf,
    out: Option<&PathBuf>,
    plots_dir: Option<&PathBuf>,
    quiet: bool,
) -> anyhow::Result<ExitCode> {
    let text = read_input(path)?;
    let output = match run_doc(&text, path, quiet, Some("reconcile"))? {
        Ok(o) => o,
        Err(code) => return Ok(code),
    };
    let doc = JobResultDoc::from(&output);
    finite_or_fail(&doc)?;
    let JobResultDoc::Reconcile(r) = &doc else {
        anyhow::bail!("a reconcile job produced another kind of result");
    };
    if let Some(p) = out {
        let json = serde_json::to_string_pretty(&doc).context("serialising the result")?;
        std::fs::write(p, json + "\n").with_context(|| format!("writing {}", p.display()))?;
    }
    if let Some(dir) = plots_dir {
        write_plots(&doc, dir)?;
    }
    let mut stdout = std::io::stdout().lock();
    writeln!(stdout, "{}", r.verdict).context("writing standard output")?;
    for f in &r.findings {
        writeln!(stdout, "  - {f}").context("writing standard output")?;
    }
    for d in r.direction_checks.iter().filter(|d| d.direction == "contradicts" || d.direction == "supports") {
        writeln!(stdout, "  direction check, {}", d.text).context("writing standard output")?;
    }
    if let Some(dir) = plots_dir {
        writeln!(stdout, "{} plots written to {}", r.plots.len(), dir.display()).context("writing standard output")?;
    }
    Ok(ExitCode::SUCCESS)
}

/// `boresim analyze MANIFEST.json`: the manifest is a `recording_analysis` document without its `kind`.
fn analyze(path: &PathBuf, out: Option<&PathBuf>, opts: &OutputArgs, quiet: bool) -> anyhow::Result<ExitCode> {
    let text = read_input(path)?;
    let mut value: serde_json::Value = match serde_json::from_str(&text) {
        Ok(v) => v,
        Err(e) => {
            eprintln!("error: {}: invalid manifest: {e}", path.display());
            return Ok(ExitCode::from(EXIT_BAD_INPUT));
        }
    };
    if let Some(obj) = value.as_object_mut() {
        obj.insert("kind".into(), serde_json::Value::String("recording_analysis".into()));
    }
    run_text(&serde_json::to_string(&value)?, path, out, opts, quiet)
}
