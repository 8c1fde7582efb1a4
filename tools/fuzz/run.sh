#!/bin/sh
# Fuzzes one target of tools/fuzz with AFL++ until it has run EXECS cases (or for SECONDS, when
# given), on one core at the lowest priority. Findings land in corpus/TARGET/default/crashes (and hangs); a second run
# resumes from corpus/TARGET.
#
# EXECS counts every case of corpus/TARGET: a resumed run takes up its cases and crashes. A new
# count starts in a fresh corpus/TARGET; SEEDS then names its starting inputs (default
# seeds/TARGET), e.g. the queue of a run moved aside.
#
#   tools/fuzz/run.sh TARGET [EXECS [SECONDS]]   TARGET: ply las laz text e57 catalog profile drawing survey
#   SEEDS=corpus/laz-run1/default/queue tools/fuzz/run.sh laz 10000000
set -eu
cd "$(dirname "$0")"
target=$1
execs=${2:-10000000}
limit=${3:+-V $3}
# Built with the laz crate uninstrumented (plain-rustc.sh says why), in a target folder of its
# own: cargo does not rebuild a dependency when only RUSTC_WRAPPER changes.
export CARGO_TARGET_DIR="$PWD/target-plain"
bin="$CARGO_TARGET_DIR/release/$target"
test -x "$bin" || RUSTC_WRAPPER="$PWD/plain-rustc.sh" cargo afl build --release
mkdir -p corpus
AFL_NO_UI=1 AFL_SKIP_CPUFREQ=1 AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1 AFL_AUTORESUME=1 \
    nice -n 19 cargo afl fuzz -i "${SEEDS:-seeds/$target}" -o "corpus/$target" -E "$execs" $limit -t 1000 \
    "$bin"
