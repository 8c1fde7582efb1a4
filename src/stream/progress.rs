//! What a person at a terminal sees while zedi works: one line on stderr, drawn only when stderr
//! is a terminal (never in cron or CI logs).
//!
//! ```text
//! ⠙  4s site a (2/12) · reading 1/2: bounds and sample ██████░░░░  61% of 25 M · 12 M points/s
//! ⠹  1s site a (2/12) · outliers
//! ```
//!
//! A command holds an [`Activity`]: a spinner naming the stage ([`set_stage`]), ticking five
//! times a second, so the line never stays still for more than a second even in stages that
//! have nothing to count. A pass over the input ([`Progress`], from the stream) turns the same
//! line into a bar with a count and a rate, and back into the spinner when the pass ends.
//! Messages printed while the line is shown go through [`eprint_line`], which lifts the line
//! out of the way first.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressState, ProgressStyle};

/// The names the line shows: a context (the site of a survey), the stage, and the passes over
/// the input counted against those the command plans.
struct Names {
    context: String,
    stage: String,
    passes_done: u32,
    passes_planned: u32,
}

static NAMES: Mutex<Names> = Mutex::new(Names {
    context: String::new(),
    stage: String::new(),
    passes_done: 0,
    passes_planned: 0,
});

/// The line of the [`Activity`] being shown, if any: stages rename it, passes borrow it.
static LIVE: Mutex<Option<ProgressBar>> = Mutex::new(None);

/// How often the line is redrawn whatever happens, so it never looks stuck.
const TICK: Duration = Duration::from_millis(200);

/// `"reading 1/2: bounds and sample"`; without a plan (`of` 0) or past it, `"reading 3: …"`.
pub fn reading_label(pass: u32, of: u32, what: &str) -> String {
    if pass <= of {
        format!("reading {pass}/{of}: {what}")
    } else {
        format!("reading {pass}: {what}")
    }
}

/// `"site a (2/12) · outliers"`: the stage within its context, or the stage alone.
pub fn labelled(context: &str, stage: &str) -> String {
    match (context.is_empty(), stage.is_empty()) {
        (true, _) => stage.to_string(),
        (false, true) => context.to_string(),
        (false, false) => format!("{context} · {stage}"),
    }
}

/// A rate a person reads at a glance: `"12 M points/s"`, `"2.3 M points/s"`, `"850 k
/// points/s"`; empty before there is a rate to show.
pub fn human_rate(points_per_sec: f64) -> String {
    let r = points_per_sec;
    if r.is_finite() && r > 0.0 {
        format!("{} points/s", human(r))
    } else {
        String::new()
    }
}

/// A count a person reads at a glance: `"25 M"`, `"3.0 M"`, `"850 k"`, `"999"`.
pub fn human_count(n: u64) -> String {
    human(n as f64)
}

/// Two or three digits and a unit: millions, thousands, or the number itself.
fn human(v: f64) -> String {
    if v >= 1e7 {
        format!("{:.0} M", v / 1e6)
    } else if v >= 1e6 {
        format!("{:.1} M", v / 1e6)
    } else if v >= 1e3 {
        format!("{:.0} k", v / 1e3)
    } else {
        format!("{v:.0}")
    }
}

/// The line's words now.
fn current_label() -> String {
    NAMES
        .lock()
        .map(|n| labelled(&n.context, &n.stage))
        .unwrap_or_default()
}

/// The bar being shown, if any (a clone: a handle on the same line).
fn live() -> Option<ProgressBar> {
    LIVE.lock().ok().and_then(|l| l.clone())
}

/// Names the work under way until named again (`""` to clear), and shows it on the line with
/// the stage's own elapsed time.
pub fn set_stage(name: &str) {
    let changed = match NAMES.lock() {
        Ok(mut n) if n.stage != name => {
            name.clone_into(&mut n.stage);
            true
        }
        _ => false,
    };
    if let (true, Some(bar)) = (changed, live()) {
        bar.set_message(current_label());
        bar.reset_elapsed();
    }
}

/// Names what the next stages belong to (`"site a (2/12)"`; `""` for none). The stage of the
/// previous context is over: none is named until the next [`set_stage`].
pub fn set_context(context: &str) {
    if let Ok(mut n) = NAMES.lock() {
        context.clone_into(&mut n.context);
        n.stage.clear();
    }
    if let Some(bar) = live() {
        bar.set_message(current_label());
        bar.reset_elapsed();
    }
}

/// Says how many passes over its input the command (or the site) is about to make, so that each
/// pass is shown as "reading k/n"; the count starts again at 1.
pub fn plan_passes(n: u32) {
    if let Ok(mut names) = NAMES.lock() {
        names.passes_done = 0;
        names.passes_planned = n;
    }
}

/// Names the next pass over the input (`"bounds and sample"` → "reading 1/2: bounds and
/// sample").
pub fn reading(what: &str) {
    let label = match NAMES.lock() {
        Ok(mut n) => {
            n.passes_done += 1;
            reading_label(n.passes_done, n.passes_planned, what)
        }
        Err(_) => return,
    };
    set_stage(&label);
}

/// A pass named as [`reading`] when it decodes the input, else a stage named `what` (a later
/// stage reading what an earlier one kept).
pub fn pass(decodes_input: bool, what: &str) {
    if decodes_input {
        reading(what);
    } else {
        set_stage(what);
    }
}

/// Prints one line on stderr, lifting the progress line out of its way.
pub fn eprint_line(line: &str) {
    match live() {
        Some(bar) => bar.suspend(|| eprintln!("{line}")),
        None => eprintln!("{line}"),
    }
}

/// Removes the progress line for the rest of the command (its results are being printed).
pub fn end() {
    let bar = LIVE.lock().ok().and_then(|mut l| l.take());
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
}

/// The spinner of a whole command: shown while this lives (when wanted and stderr is a
/// terminal), cleared when it is dropped.
#[derive(Debug)]
pub struct Activity {
    bar: Option<ProgressBar>,
}

impl Activity {
    /// Starts the line, or nothing when `wanted` is false (`--quiet`) or stderr is not a
    /// terminal.
    pub fn start(wanted: bool) -> Activity {
        if !wanted || !std::io::stderr().is_terminal() {
            return Activity { bar: None };
        }
        let bar = ProgressBar::new_spinner();
        bar.set_style(spinner_style());
        bar.set_message(current_label());
        bar.enable_steady_tick(TICK);
        if let Ok(mut l) = LIVE.lock() {
            *l = Some(bar.clone());
        }
        Activity { bar: Some(bar) }
    }
}

impl Drop for Activity {
    fn drop(&mut self) {
        if let Some(bar) = self.bar.take() {
            end();
            bar.finish_and_clear();
        }
    }
}

/// `⠹ 1s outliers`. The stage's words take the width the line has (`wide_msg`), cut at the
/// terminal's edge rather than wrapped onto a second line.
fn spinner_style() -> ProgressStyle {
    ProgressStyle::with_template("{spinner} {elapsed:>3} {wide_msg}")
        .unwrap_or_else(|_| ProgressStyle::default_spinner())
}

/// A pass's bar, with its rate; a count without a bar when the total is unknown (text clouds).
/// The right side is short (≈ 40 columns) so that on an 80-column terminal half is left for the
/// stage's words.
fn pass_style(total_known: bool) -> ProgressStyle {
    let template = if total_known {
        "{spinner} {elapsed:>3} {wide_msg} {bar:10} {percent:>3}% of {total}{rate}"
    } else {
        "{spinner} {elapsed:>3} {wide_msg} {count} points{rate}"
    };
    ProgressStyle::with_template(template)
        .map(|st| {
            st.with_key("rate", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                let rate = human_rate(s.per_sec());
                if !rate.is_empty() {
                    let _ = write!(w, " · {rate}");
                }
            })
            .with_key("total", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = w.write_str(&human_count(s.len().unwrap_or(0)));
            })
            .with_key("count", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = w.write_str(&human_count(s.pos()));
            })
        })
        .unwrap_or_else(|_| ProgressStyle::default_bar())
}

/// Progress of a stream, in records.
#[derive(Debug)]
pub struct Progress {
    bar: Option<ProgressBar>,
    /// Whether the bar is the [`Activity`]'s line, handed back as a spinner when done.
    borrowed: bool,
}

impl Progress {
    /// A bar for `total` records (a count when unknown), or nothing when `wanted` is false or
    /// stderr is not a terminal. It is the command's line when one is shown.
    pub fn new(wanted: bool, total: Option<u64>) -> Progress {
        if !wanted || !std::io::stderr().is_terminal() {
            return Progress {
                bar: None,
                borrowed: false,
            };
        }
        let (bar, borrowed) = match live() {
            Some(bar) => (bar, true),
            None => (ProgressBar::no_length(), false),
        };
        bar.reset();
        match total {
            Some(n) => bar.set_length(n),
            None => bar.unset_length(),
        }
        bar.set_style(pass_style(total.is_some()));
        bar.set_message(current_label());
        bar.enable_steady_tick(TICK);
        Progress {
            bar: Some(bar),
            borrowed,
        }
    }

    /// Records `n` more records done.
    pub fn advance(&self, n: u64) {
        if let Some(bar) = &self.bar {
            bar.inc(n);
        }
    }

    /// Records `done` records done in all (for writers that count their own).
    pub fn set_done(&self, done: u64) {
        if let Some(bar) = &self.bar {
            bar.set_position(done);
        }
    }

    /// Ends the pass: the command's line becomes its spinner again; a bar of its own is removed.
    pub fn finish(&self) {
        match (&self.bar, self.borrowed) {
            (Some(bar), true) => {
                bar.set_style(spinner_style());
                bar.reset();
            }
            (Some(bar), false) => bar.finish_and_clear(),
            (None, _) => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pass_is_named_against_the_plan() {
        assert_eq!(
            reading_label(1, 2, "bounds and sample"),
            "reading 1/2: bounds and sample"
        );
        assert_eq!(
            reading_label(2, 2, "ROI, ground and candidates"),
            "reading 2/2: ROI, ground and candidates"
        );
        // Unplanned, or a pass more than planned: no denominator that would lie.
        assert_eq!(reading_label(1, 0, "tiles"), "reading 1: tiles");
        assert_eq!(reading_label(3, 2, "tiles"), "reading 3: tiles");
    }

    #[test]
    fn a_stage_is_named_within_its_context() {
        assert_eq!(labelled("", "outliers"), "outliers");
        assert_eq!(
            labelled("site a (2/12)", "reading 1/2: bounds and sample"),
            "site a (2/12) · reading 1/2: bounds and sample"
        );
        assert_eq!(labelled("site a (2/12)", ""), "site a (2/12)");
    }

    #[test]
    fn counts_read_at_a_glance() {
        assert_eq!(human_count(25_165_824), "25 M");
        assert_eq!(human_count(3_000_000), "3.0 M");
        assert_eq!(human_count(850_400), "850 k");
        assert_eq!(human_count(999), "999");
    }

    #[test]
    fn rates_read_at_a_glance() {
        assert_eq!(human_rate(123_456_789.0), "123 M points/s");
        assert_eq!(human_rate(2_345_678.0), "2.3 M points/s");
        assert_eq!(human_rate(850_400.0), "850 k points/s");
        assert_eq!(human_rate(40.2), "40 points/s");
        // Before the first chunk there is no rate to show (indicatif gives 0 or NaN).
        assert_eq!(human_rate(0.0), "");
        assert_eq!(human_rate(f64::NAN), "");
    }
}
