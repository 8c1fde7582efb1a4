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
#
# NAME runs a further instance on the same corpus (afl-fuzz -S NAME), on a second core: instances
# share their finds, each counts its own cases, and the target's count is their sum
# (`afl-whatsup -s corpus/TARGET`).
#
#   tools/fuzz/run.sh laz 10000000 & NAME=second tools/fuzz/run.sh laz 10000000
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
# nice alone does not yield under the kernel's autogroups (a setsid'd run is a session of its
# own, weighed as one against each other session), so a run that leads its session (started
# with setsid) nices its session too; a run inside a terminal's session leaves it alone. A case that
# overruns -t when the fuzzer is starved is confirmed as a hang only if it overruns
# AFL_HANG_TMOUT too (starved, every "hang" of session 16 re-ran in 42–227 ms).
if [ "$(ps -o sid= -p $$ | tr -d ' ')" = "$$" ]; then
    { echo 19 > /proc/self/autogroup; } 2>/dev/null || true
fi
AFL_HANG_TMOUT=${AFL_HANG_TMOUT:-10000} AFL_NO_UI=1 AFL_SKIP_CPUFREQ=1 AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1 AFL_AUTORESUME=1 \
    nice -n 19 cargo afl fuzz -i "${SEEDS:-seeds/$target}" -o "corpus/$target" -E "$execs" $limit -t 1000 ${NAME:+-S "$NAME"} \
    "$bin"
