//! A progress bar on stderr, drawn only when stderr is a terminal (never in cron or CI logs).

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::Duration;

/// What the process is doing, shown before the bar ("reading 2/3: ground and candidates");
/// empty: nothing named.
static STAGE: Mutex<String> = Mutex::new(String::new());

/// Names the work the next bars measure, until named again (`""` to clear). A stage that
/// streams its input more than once says which pass it is in.
pub fn set_stage(name: &str) {
    if let Ok(mut s) = STAGE.lock() {
        name.clone_into(&mut s);
    }
}

fn stage() -> String {
    STAGE.lock().map(|s| s.clone()).unwrap_or_default()
}

/// Progress of a stream, in records.
#[derive(Debug)]
pub struct Progress {
    bar: Option<indicatif::ProgressBar>,
}

impl Progress {
    /// A bar for `total` records (a spinner when unknown), or nothing when `wanted` is false or
    /// stderr is not a terminal.
    pub fn new(wanted: bool, total: Option<u64>) -> Progress {
        if !wanted || !std::io::stderr().is_terminal() {
            return Progress { bar: None };
        }
        let bar = match total {
            Some(n) => indicatif::ProgressBar::new(n),
            None => indicatif::ProgressBar::new_spinner(),
        };
        // The rate in millions of points a second, which a person reads at a glance.
        let style = indicatif::ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {msg}{wide_bar} {human_pos}/{human_len} points ({mrate}, {eta})",
        )
        .map(|st| {
            st.with_key(
                "mrate",
                |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                    let _ = write!(w, "{:.2} M points/s", s.per_sec() / 1e6);
                },
            )
        })
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
        bar.set_style(style);
        let name = stage();
        if !name.is_empty() {
            bar.set_message(format!("{name} "));
        }
        // Redrawn five times a second even while a chunk is worked on: never blank for long.
        bar.enable_steady_tick(Duration::from_millis(200));
        Progress { bar: Some(bar) }
    }

    /// Records `n` more records done.
    pub fn advance(&self, n: u64) {
        if let Some(bar) = &self.bar {
            bar.inc(n);
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
