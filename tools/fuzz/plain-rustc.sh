#!/usr/bin/env bash
# A RUSTC_WRAPPER for `cargo afl build` that compiles the crates named in ZEDI_FUZZ_PLAIN
# (default: laz) without AFL's coverage instrumentation (the sancov pass and its options), and
# every other crate as cargo-afl asks. The laz crate builds its arithmetic models for every
# chunk it starts; instrumented, that is 20–40 ms a case and held the `laz` target at ~30 cases
# a second. Its panics are not findings anyway (zedi's stream guard catches them), while an
# abort or a hang still is; zedi's own code keeps its coverage.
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
    exec "$rustc" "${kept[@]}"
  fi
done
exec "$rustc" "${args[@]}"
