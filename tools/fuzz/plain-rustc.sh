#!/usr/bin/env bash
# A RUSTC_WRAPPER for `cargo afl build` that compiles the crates named in ZEDI_FUZZ_PLAIN
# (default: laz) without AFL's coverage instrumentation (the sancov pass and its options), and
# every other crate as cargo-afl asks. The laz crate builds its arithmetic models for every
# chunk it starts; instrumented, that is 20–40 ms a case and held the `laz` target at ~30 cases
# a second. Its panics are not findings anyway (zedi's stream guard catches them), while an
# abort or a hang still is; zedi's own code keeps its coverage. Those crates also build without
# the debug assertions and overflow checks cargo-afl turns on for every crate (laz's model set-up
# is most of a `laz` case). The laz crate's generic code (its decoders, for zedi's reader type)
# is compiled inside the crates that use it, so it keeps both: only a patch of laz could change
# that, and this target fuzzes the laz that zedi ships.
#
#   RUSTC_WRAPPER=$PWD/plain-rustc.sh cargo afl build --release
rustc=$1
shift
args=("$@")
plain=" ${ZEDI_FUZZ_PLAIN:-laz} "
for ((i = 0; i + 1 < ${#args[@]}; i++)); do
  if [[ ${args[i]} == --crate-name && $plain == *" ${args[i + 1]} "* ]]; then
    kept=()
    for ((j = 0; j < ${#args[@]}; j++)); do
      a=${args[j]}
      next=${args[j + 1]:-}
      if [[ $a == -C && ($next == passes=sancov-module || $next == llvm-args=-sanitizer-coverage*) ]]; then
        ((j++))
        continue
      fi
      [[ $a == -Cpasses=sancov-module || $a == -Cllvm-args=-sanitizer-coverage* ]] && continue
      kept+=("$a")
    done
    # cargo-afl's RUSTFLAGS turn on debug assertions and overflow checks for every crate, after
    # the profile's own flags (so a `[profile.release.package.laz]` cannot undo them); the last
    # flag wins.
    exec "$rustc" "${kept[@]}" -C debug-assertions=off -C overflow-checks=off
  fi
done
exec "$rustc" "${args[@]}"
