//! The command line: arguments (`args`), one module per subcommand, and the exit-code policy.
//!
//! Exit codes: 0 success; 1 the input or the system failed (bad file, unreadable, disk full, an
//! output that would replace an input); 2 bad usage (clap's own code); a closed stdout
//! (`zedi info | head`) ends quietly with 0; `zedi survey`: 3 some sites failed, 4 the output
//! folder is busy ([`Exit`]); 130 and 143 stopped by SIGINT and SIGTERM (partial outputs removed,
//! `zedi::io::guard`).

mod args;
mod clean;
mod convert;
mod demo;
mod explain;
mod hough;
mod info;
mod run;
mod survey;
mod synth;
mod volume;

use std::io::Write;
use std::process::ExitCode;

use clap::{CommandFactory, FromArgMatches};

use args::{Cli, Command};
use zedi::stream::{progress, StreamOptions};

/// A usage error found after parsing (an option value that cannot work): exit code 2.
#[derive(Debug)]
pub(crate) struct Usage(pub(crate) String);

impl std::fmt::Display for Usage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Usage {}

/// An outcome with its own exit code (`zedi survey`: 3 some sites failed, 4 busy), and the one
/// line to print on stderr (none when empty).
#[derive(Debug)]
pub(crate) struct Exit {
    pub(crate) code: u8,
    pub(crate) msg: String,
}

impl std::fmt::Display for Exit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.msg)
    }
}

impl std::error::Error for Exit {}

/// Settings every subcommand shares, from the global flags.
pub(crate) struct Global {
    pub(crate) quiet: bool,
    pub(crate) verbose: u8,
    pub(crate) stream: StreamOptions,
}

impl Global {
    /// Prints a note on stderr unless `--quiet`.
    pub(crate) fn note(&self, msg: &str) {
        if !self.quiet {
            progress::eprint_line(&format!("zedi: {msg}"));
        }
    }

    /// Prints a warning on stderr unless `--quiet`.
    pub(crate) fn warn(&self, msg: &str) {
        if !self.quiet {
            progress::eprint_line(&format!("zedi: warning: {msg}"));
        }
    }

    /// Prints each of `lines` (what stages decided) on stderr with `-v`.
    pub(crate) fn explain(&self, lines: &[String]) {
        lines.iter().for_each(|l| self.debug(l));
    }

    /// Prints a detail on stderr with `-v`.
    pub(crate) fn debug(&self, msg: &str) {
        if self.verbose > 0 {
            progress::eprint_line(&format!("zedi: {msg}"));
        }
    }
}

/// Exits on a command line clap refuses. A value that does not parse (`--tile abc`, `--sor-k
/// nan`) is one line naming the option, as zedi's own range checks print; help, the version
/// and the other errors (a missing argument, with the usage) are clap's own.
fn parse_error(e: clap::Error) -> ! {
    use clap::error::ErrorKind;
    if matches!(
        e.kind(),
        ErrorKind::InvalidValue | ErrorKind::ValueValidation
    ) {
        let text = e.to_string();
        let line = text.lines().next().unwrap_or_default();
        eprintln!("zedi: {}", line.strip_prefix("error: ").unwrap_or(line));
        std::process::exit(2);
    }
    e.exit()
}

pub(crate) fn main() -> ExitCode {
    // As `Cli::parse()` does (same errors, same exit codes), keeping the matches: `zedi hough`
    // asks which options were given on the command line.
    let matches = Cli::command()
        .try_get_matches()
        .unwrap_or_else(|e| parse_error(e));
    let cli = Cli::from_arg_matches(&matches)
        .unwrap_or_else(|e| parse_error(e.format(&mut Cli::command())));
    quiet_panics(cli.verbose);
    // Before any thread starts: SIGINT and SIGTERM remove partial outputs, exit 130 and 143.
    zedi::io::guard::handle_stop_signals();
    let stream = match stream_options(&cli, &matches) {
        Ok(s) => s,
        Err(Usage(msg)) => {
            eprintln!("zedi: {msg}");
            return ExitCode::from(2);
        }
    };
    // The LAZ decompressor runs on rayon's global pool: size it as asked.
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(stream.threads)
        .build_global();
    let mut stream = stream;
    stream.nonfinite = cli.nonfinite.into();
    stream.progress = !cli.quiet;
    let global = Global {
        quiet: cli.quiet,
        verbose: cli.verbose,
        stream,
    };
    // The progress line of the whole command, cleared before the outcome is printed.
    let activity = progress::Activity::start(!cli.quiet);
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match &cli.command {
        Command::Info(a) => info::run(&global, a),
        Command::Convert(a) => convert::run(&global, a),
        Command::Synth(a) => synth::run(&global, a),
        Command::Clean(a) => clean::run(&global, a),
        Command::Volume(a) => volume::run(&global, a),
        Command::Run(a) => run::run(&global, a),
        Command::Survey(a) => survey::run(&global, a),
        Command::SurveyMerge(a) => survey::merge(&global, a),
        Command::Demo(a) => demo::run(&global, a),
        Command::Hough(a) => hough::run(
            &global,
            a,
            matches
                .subcommand_matches("hough")
                .expect("invariant: the hough subcommand was parsed"),
        ),
    }));
    drop(activity);
    // A stop signal's cleanup may be what failed the command: its exit code (130, 143) wins.
    zedi::io::guard::wait_if_stopping();
    let outcome = match outcome {
        Ok(o) => o,
        Err(payload) => {
            eprintln!(
                "zedi: internal error (a bug, please report it): {}",
                panic_message(payload.as_ref()).replace('\n', " ")
            );
            return ExitCode::from(101);
        }
    };
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<Exit>().is_some() => {
            let x = e.downcast_ref::<Exit>().expect("invariant: checked above");
            if !x.msg.is_empty() {
                eprintln!("zedi: {}", x.msg);
            }
            ExitCode::from(x.code)
        }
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

/// The stream's threads and chunk size, checked, with the chunks in flight planned within a
/// quarter of the command's `--memory` (of [`zedi::limits::DEFAULT_MEMORY`] for commands
/// without it). When they do not fit, the default chunk size shrinks (the results do not depend
/// on it), or for `synth` and `demo`, whose scene does, the default thread count; what was given
/// and still does not fit is refused.
/// The smallest chunk a default chunk size shrinks to.
const MIN_CHUNK: u64 = 4096;

fn stream_options(cli: &Cli, matches: &clap::ArgMatches) -> Result<StreamOptions, Usage> {
    use zedi::limits::{self, CHUNK_POINTS, THREADS};
    let mut threads = match cli.threads {
        Some(n) => THREADS.check_option(n as f64).map_err(Usage)? as usize,
        None => zedi::stream::default_threads().clamp(1, THREADS.max as usize),
    };
    if let Some(n) = cli.chunk_points {
        CHUNK_POINTS.check_option(n as f64).map_err(Usage)?;
    }
    let (command, sub) = matches
        .subcommand()
        .expect("invariant: clap requires a subcommand");
    let memory = sub
        .try_get_one::<String>("memory")
        .ok()
        .flatten()
        .map(|m| limits::memory_bytes(m).map_err(Usage))
        .transpose()?;
    let budget = memory.unwrap_or(limits::DEFAULT_MEMORY) / 4;
    // Readers hold their own working set within the same quarter (E57's XML and packets).
    zedi::io::set_read_budget(budget);
    // The widest chunk: every column and the LAS records.
    let widest = zedi::cloud::Columns {
        las_records: true,
        ..zedi::cloud::Columns::ALL
    }
    .bytes_per_point() as u64;
    let in_flight = |threads: usize, chunk: usize| (threads as u64 + 1) * chunk as u64 * widest;
    let scene_chunk = matches!(command, "synth" | "demo");
    let mut chunk = cli
        .chunk_points
        .unwrap_or(zedi::stream::DEFAULT_CHUNK_POINTS);
    if in_flight(threads, chunk) > budget && cli.chunk_points.is_none() && !scene_chunk {
        chunk = (budget / in_flight(threads, 1)).clamp(MIN_CHUNK, chunk as u64) as usize;
    }
    if in_flight(threads, chunk) > budget && cli.threads.is_none() {
        threads = (budget / in_flight(0, chunk)).saturating_sub(1).max(1) as usize;
    }
    // One thread on chunks of the smallest default size is always allowed.
    let floor = threads == 1 && cli.chunk_points.is_none();
    if in_flight(threads, chunk) > budget && !floor {
        return Err(Usage(format!(
            "--threads {threads} on chunks of {chunk} points (--chunk-points) hold up to {} in flight, over a quarter of {} ({}): give fewer threads or points per chunk",
            limits::size(in_flight(threads, chunk)),
            memory.map_or("the 1 GiB of commands without --memory".to_string(), |m| {
                format!("--memory {}", limits::size(m))
            }),
            limits::size(budget),
        )));
    }
    let mut stream = StreamOptions::with_threads(threads);
    stream.chunk_points = chunk;
    Ok(stream)
}

/// Panics inside decoders are caught by the library and become ordinary one-line errors (see
/// `stream::guard`); the default hook would first print a multi-line message. So the hook is
/// silent (with `-v` it prints the full message, for bug reports), and `main` turns any panic
/// that reaches it into one line and exit code 101.
fn quiet_panics(verbose: u8) {
    if verbose == 0 {
        std::panic::set_hook(Box::new(|_| {}));
    }
}

/// The message of a panic payload.
pub(crate) fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown cause".into())
}

/// The error and its causes on one line.
pub(crate) fn one_line(e: &anyhow::Error) -> String {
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
    // The results are the command's last word: the progress line would only repeat the last
    // stage under them.
    progress::end();
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())?;
    out.flush()?;
    Ok(())
}
