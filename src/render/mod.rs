//! What a person looks at or opens elsewhere: the plots of every result kind (SVG) and its exports (CSV tables,
//! CutPro `.frf`, UFF 58). Everything here is drawn from a result *document*, so the service renders any stored
//! result and the CLI the one it just computed, the same way. A layer of its own, above the documents and below
//! the service (`src/tidy_tests.rs`).

mod band_plot;
pub mod chart;
pub mod export;
mod plots;
mod recordings;

use crate::documents::JobResultDoc;
use crate::documents::stability::SafeDepthResultDoc;
use crate::formats::FormatError;

pub use export::{Table, tables};

type Draw<'a> = Box<dyn Fn() -> Result<String, RenderError> + 'a>;

/// One plot of a result: its name, title and how to draw it (built by `plots.rs` and `recordings.rs`).
struct PlotSpec<'a> {
    name: String,
    title: String,
    draw: Draw<'a>,
}

#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("the plot could not be drawn: {0}")]
    Draw(String),
    #[error("nothing to plot: the result has no finite values for this plot")]
    NoData,
    #[error("no plot {name:?}; this result has: {have}")]
    UnknownPlot { name: String, have: String },
    #[error("no table {name:?}; this result has: {have}")]
    UnknownTable { name: String, have: String },
    #[error("{0}")]
    NotAvailable(String),
    #[error(transparent)]
    Format(#[from] FormatError),
}

/// A plot a result has.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlotEntry {
    pub name: String,
    pub title: String,
}

/// The `kind` of a result document.
pub fn kind_of(doc: &JobResultDoc) -> &'static str {
    match doc {
        JobResultDoc::Modal(_) => "modal",
        JobResultDoc::ForcedResponse(_) => "forced_response",
        JobResultDoc::FrfSweep(_) => "frf_sweep",
        JobResultDoc::ParametricMap(_) => "parametric_map",
        JobResultDoc::Stability(_) => "stability",
        JobResultDoc::Cutting(_) => "cutting",
        JobResultDoc::CuttingScan(_) => "cutting_scan",
        JobResultDoc::OverhangLimit(_) => "overhang_limit",
        JobResultDoc::RecordingAnalysis(_) => "recording_analysis",
        JobResultDoc::Reconcile(_) => "reconcile",
    }
}

/// The plots a result has, by name and title (nothing is drawn).
pub fn plot_entries(doc: &JobResultDoc) -> Vec<PlotEntry> {
    plots::entries(doc)
}

/// One plot of a result as an SVG document.
pub fn plot(doc: &JobResultDoc, name: &str) -> Result<String, RenderError> {
    let specs = plots::specs(doc);
    match specs.iter().find(|s| s.name == name) {
        Some(s) => (s.draw)(),
        None => Err(RenderError::UnknownPlot {
            name: name.to_owned(),
            have: specs.iter().map(|s| s.name.as_str()).collect::<Vec<_>>().join(", "),
        }),
    }
}

/// Every plot of a result: (name, SVG).
pub fn all_plots(doc: &JobResultDoc) -> Result<Vec<(String, String)>, RenderError> {
    plots::specs(doc).into_iter().map(|s| Ok(((s.draw)()?, s.name)).map(|(svg, name)| (name, svg))).collect()
}

/// The safe-depth answer as a plot (the envelope over the search range with the chosen speed marked).
pub fn safe_depth_plot(doc: &SafeDepthResultDoc) -> Result<String, RenderError> {
    plots::safe_depth(doc)
}

/// A file format a result can be exported to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExportFormat {
    Json,
    Csv,
    CutproFrf,
    Uff58,
}

impl ExportFormat {
    pub fn name(self) -> &'static str {
        match self {
            ExportFormat::Json => "json",
            ExportFormat::Csv => "csv",
            ExportFormat::CutproFrf => "frf",
            ExportFormat::Uff58 => "uff58",
        }
    }
    pub fn extension(self) -> &'static str {
        match self {
            ExportFormat::Json => "json",
            ExportFormat::Csv => "csv",
            ExportFormat::CutproFrf => "frf",
            ExportFormat::Uff58 => "uff",
        }
    }
    pub fn content_type(self) -> &'static str {
        match self {
            ExportFormat::Json => "application/json",
            ExportFormat::Csv => "text/csv; charset=utf-8",
            ExportFormat::CutproFrf => "text/plain; charset=utf-8",
            ExportFormat::Uff58 => "application/octet-stream",
        }
    }
    pub fn parse(s: &str) -> Option<Self> {
        [ExportFormat::Json, ExportFormat::Csv, ExportFormat::CutproFrf, ExportFormat::Uff58]
            .into_iter()
            .find(|f| f.name() == s)
    }
}

/// An export a result offers.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ExportEntry {
    pub format: ExportFormat,
    pub table: Option<&'static str>,
    pub title: String,
}

/// Every export a result offers: JSON, a CSV per table, `.frf` for a complex receptance, UFF 58 for any FRF.
pub fn export_entries(doc: &JobResultDoc) -> Vec<ExportEntry> {
    let mut v = vec![ExportEntry { format: ExportFormat::Json, table: None, title: "result document (JSON)".into() }];
    v.extend(tables(doc).into_iter().map(|t| ExportEntry {
        format: ExportFormat::Csv,
        table: Some(t.name),
        title: format!("{} (CSV)", t.title),
    }));
    match export::frf_of(doc) {
        Ok(export::FrfExport::Complex(..)) => {
            v.push(ExportEntry {
                format: ExportFormat::CutproFrf,
                table: None,
                title: "receptance, CutPro .frf".into(),
            });
            v.push(ExportEntry { format: ExportFormat::Uff58, table: None, title: "receptance, UFF 58".into() });
        }
        Ok(export::FrfExport::Magnitude { .. }) => {
            v.push(ExportEntry { format: ExportFormat::Uff58, table: None, title: "gain, UFF 58 (real)".into() });
        }
        Err(_) => {}
    }
    v
}

/// A file: its bytes and the file name's suffix (`modes.csv`, `frf`, …).
pub struct Export {
    pub bytes: Vec<u8>,
    pub suffix: String,
}

/// The result in `format` (`table` picks a CSV table; `None` = the first). JSON is the caller's (it has the
/// document's bytes); asked here it is re-serialised.
pub fn export(doc: &JobResultDoc, format: ExportFormat, table: Option<&str>) -> Result<Export, RenderError> {
    if table.is_some() && format != ExportFormat::Csv {
        return Err(RenderError::NotAvailable(format!("`table` applies to format=csv only, not {}", format.name())));
    }
    match format {
        ExportFormat::Json => Ok(Export {
            bytes: serde_json::to_vec_pretty(doc).map_err(|e| RenderError::Draw(format!("json: {e}")))?,
            suffix: "json".into(),
        }),
        ExportFormat::Csv => {
            let all = tables(doc);
            let have = || all.iter().map(|t| t.name).collect::<Vec<_>>().join(", ");
            let t = match table {
                None => all.first().ok_or_else(|| RenderError::NotAvailable("this result has no table".into()))?,
                Some(name) => all
                    .iter()
                    .find(|t| t.name == name)
                    .ok_or_else(|| RenderError::UnknownTable { name: name.to_owned(), have: have() })?,
            };
            Ok(Export { bytes: export::csv(t)?, suffix: format!("{}.csv", t.name) })
        }
        ExportFormat::CutproFrf => Ok(Export { bytes: export::cutpro(doc)?, suffix: "frf".into() }),
        ExportFormat::Uff58 => Ok(Export { bytes: export::uff58(doc)?, suffix: "uff".into() }),
    }
}
