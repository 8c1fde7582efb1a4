//! zedi's integration tests: one binary, one module per concern.

mod util;

mod clean;
mod cli;
mod copc;
mod errors;
mod fuzz;
mod geodata;
mod hardening;
mod hough;
mod params;
mod progress;
mod readers;
mod report;
mod roundtrip;
mod run;
mod shared;
mod survey;
mod synth;
mod trust;
mod units;
mod volume;
