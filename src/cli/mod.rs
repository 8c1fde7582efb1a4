//! The command line: arguments (`args`), one module per subcommand, and the exit-code policy.
//!
//! Exit codes: 0 success; 1 the input or the system failed (bad file, unreadable, disk full);
//! 2 bad usage (clap's own code); a closed stdout (`zedi info | head`) ends quietly with 0.

mod args;
mod convert;
mod info;
mod synth;

use std::io::Write;
use std::process::ExitCode;

use clap::Parser;

use args::{Cli, Command};
use zedi::stream::StreamOptions;

/// A usage error found after parsing (an option value that cannot work): exit code 2.
#[derive(Debug)]
pub(crate) struct Usage(pub(crate) String);

impl std::fmt::Display for Usage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Usage {}

/// Settings every subcommand shares, from the global flags.
pub(crate) struct Global {
    pub(crate) quiet: bool,
    pub(crate) verbose: u8,
    pub(crate) stream: StreamOptions,
}

impl Global {
    /// Prints a warning on stderr unless `--quiet`.
    pub(crate) fn warn(&self, msg: &str) {
        if !self.quiet {
            eprintln!("zedi: warning: {msg}");
        }
    }

    /// Prints a detail on stderr with `-v`.
    pub(crate) fn debug(&self, msg: &str) {
        if self.verbose > 0 {
            eprintln!("zedi: {msg}");
        }
    }
}

pub(crate) fn main() -> ExitCode {
    let cli = Cli::parse();
    quiet_panics(cli.verbose);
    let threads = cli
        .threads
        .unwrap_or_else(zedi::stream::default_threads)
        .max(1);
    // The LAZ decompressor runs on rayon's global pool: size it as asked.
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global();
    let mut stream = StreamOptions::with_threads(threads);
    stream.chunk_points = cli.chunk_points.max(1);
    stream.nonfinite = cli.nonfinite.into();
    stream.progress = !cli.quiet;
    let global = Global {
        quiet: cli.quiet,
        verbose: cli.verbose,
        stream,
    };
    let outcome = match &cli.command {
        Command::Info(a) => info::run(&global, a),
        Command::Convert(a) => convert::run(&global, a),
        Command::Synth(a) => synth::run(&global, a),
    };
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<Usage>().is_some() => {
            eprintln!("zedi: {}", one_line(&e));
            ExitCode::from(2)
        }
        Err(e) => {
            let _ = std::io::stdout().flush();
            eprintln!("zedi: {}", one_line(&e));
            ExitCode::from(1)
        }
    }
}

/// Panics that the library catches (see `stream::guard`) become ordinary one-line errors; the
/// default hook would print a second, multi-line message first. With `-v` the hook's message
/// stays, for bug reports. A panic nobody catches still ends the process with code 101, after
/// one line naming it.
fn quiet_panics(verbose: u8) {
    if verbose > 0 {
        return;
    }
    std::panic::set_hook(Box::new(|info| {
        let caught = std::thread::current().name().is_none();
        if !caught {
            eprintln!("zedi: internal error: {info}");
        }
    }));
}

/// The error and its causes on one line.
fn one_line(e: &anyhow::Error) -> String {
    let mut parts: Vec<String> = Vec::new();
    for cause in e.chain() {
        let s = cause.to_string();
        // Errors that already include their cause's text would repeat it.
        if !parts.last().is_some_and(|p| p.contains(&s)) {
            parts.push(s);
        }
    }
    parts.join(": ").replace('\n', " ")
}

fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain()
        .filter_map(|c| c.downcast_ref::<std::io::Error>())
        .any(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
}

/// Writes `text` to stdout, reporting a closed pipe as an error the caller maps to exit 0.
pub(crate) fn print(text: &str) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())?;
    out.flush()?;
    Ok(())
}
