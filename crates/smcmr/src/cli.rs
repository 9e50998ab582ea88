//! Dispatch and logging. Each subcommand is a few lines over `pipeline` in
//! [`crate::stage_cmds`] (one mesh, one stage or the whole graph) or
//! [`crate::experiment_cmds`] (manifests, the benchmark); argument shapes are in
//! [`crate::args`].

use crate::args::{Cli, Cmd};
use crate::{experiment_cmds, stage_cmds, view_cmd};
use pipeline::stages::StageDone;
use pipeline::Cache;

/// Writes one line to stdout. When the reader has gone (`smcmr psb ... | head -1`), the
/// process ends quietly with status 0 instead of panicking on the broken pipe.
pub fn out_line(s: &str) {
    use std::io::Write;
    if let Err(e) = writeln!(std::io::stdout().lock(), "{s}") {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("smcmr: error: stdout: {e}");
        std::process::exit(1);
    }
}

/// `println!` through [`out_line`].
macro_rules! out {
    ($($t:tt)*) => {
        $crate::cli::out_line(&format!($($t)*))
    };
}
pub(crate) use out;

/// Where messages go: stderr, by verbosity.
pub struct Log {
    /// `-v` count.
    pub verbose: u8,
    /// `-q`.
    pub quiet: bool,
}

impl Log {
    /// Progress and warnings (not under `-q`).
    pub fn info(&self, s: &str) {
        if !self.quiet {
            eprintln!("{s}");
        }
    }
    /// `-v` and up.
    pub fn v(&self, s: &str) {
        if self.verbose > 0 {
            eprintln!("{s}");
        }
    }
    /// `-vv` and up.
    pub fn vv(&self, s: &str) {
        if self.verbose > 1 {
            eprintln!("{s}");
        }
    }

    /// The observer of finished stages under `-v`: one line each, with a UTC timestamp.
    pub fn stage_line(d: &StageDone) {
        eprintln!(
            "{} {}: {:<9} {:>8.3}s{}",
            timestamp(),
            d.mesh,
            d.stage,
            d.seconds,
            if d.cached { " (cached)" } else { "" }
        );
    }

    /// The stage observer to hand to `pipeline`, if `-v` asks for one.
    pub fn on_stage(&self) -> Option<pipeline::stages::OnStage<'static>> {
        (self.verbose > 0).then_some(&Log::stage_line as pipeline::stages::OnStage)
    }

    /// Prints the cache's warnings, and its counts under `-v`.
    pub fn cache_report(&self, cache: &Cache) {
        for w in cache.warnings.lock().map(|w| w.clone()).unwrap_or_default() {
            self.info(&format!("warning: {w}"));
        }
        self.v(&cache.stats.summary());
    }
}

/// `HH:MM:SS.mmm` UTC wall-clock time.
fn timestamp() -> String {
    let d = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    let s = d.as_secs() % 86_400;
    format!(
        "{:02}:{:02}:{:02}.{:03}",
        s / 3600,
        s / 60 % 60,
        s % 60,
        d.subsec_millis()
    )
}

/// Runs the parsed command line.
///
/// # Errors
/// One line, printed by `main` after `smcmr: error: `.
pub fn run(cli: Cli) -> Result<(), pipeline::Error> {
    if let Some(t) = cli.threads {
        if t == 0 || t > 4096 {
            return Err(pipeline::Error::Param(format!(
                "--threads must be between 1 and 4096, got {t}"
            )));
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .map_err(|e| pipeline::Error::Param(format!("--threads: {e}")))?;
    }
    let log = Log {
        verbose: cli.verbose,
        quiet: cli.quiet,
    };
    match cli.cmd {
        Cmd::Segment(a) => stage_cmds::segment(a, &log),
        Cmd::Info(a) => stage_cmds::info(a),
        Cmd::Curvature(a) => stage_cmds::curvature(a, &log),
        Cmd::Affinity(a) => stage_cmds::affinity(a, &log),
        Cmd::Spectra(a) => stage_cmds::spectra(a, &log),
        Cmd::Sdf(a) => stage_cmds::sdf(a, &log),
        Cmd::Solve(a) => stage_cmds::solve(a, &log),
        Cmd::Cluster(a) => stage_cmds::cluster(a, &log),
        Cmd::Export(a) => stage_cmds::export(a, &log),
        Cmd::Evaluate(a) => experiment_cmds::evaluate(a),
        Cmd::Psb(a) => experiment_cmds::psb(a, &log),
        Cmd::Run(a) => experiment_cmds::run(a, &log),
        Cmd::Status(a) => experiment_cmds::status(a),
        Cmd::Clean(a) => experiment_cmds::clean(a, &log),
        Cmd::Report(a) => experiment_cmds::report(a),
        Cmd::View(a) => view_cmd::view(a, &log),
    }
}
