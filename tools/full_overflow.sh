#!/usr/bin/env bash
# The full-resolution overflow case in one go on a CUDA machine: settle the geometry, run the
# models to END s one after the other, report the two-model comparison, pack the reports.
# Env: PY (a Python with sphdem and warp; default python3), END (s, default 10), RUNS (default
# "impermeable permeable"), TOTAL (s this script may use; a run is cut to what is left), WORK
# (default /tmp/overflow_full), PACK (a .tar.xz to write the logs and reports to; optional),
# CONFIG / DEV (default full / cuda; coarse / cpu checks the script itself in minutes), CASE_DIR
# (a folder the geometry command wrote, e.g. on a CPU: used instead of settling the stones here).
set -u
t0=$(date +%s)
PY=${PY:-python3}; CONFIG=${CONFIG:-full}; DEV=${DEV:-cuda}; END=${END:-10}; TOTAL=${TOTAL:-86400}
RUNS=${RUNS:-"impermeable permeable"}; WORK=${WORK:-/tmp/overflow_full}
left() { echo $(( TOTAL - ($(date +%s) - t0) )); }
mkdir -p "$WORK" && cd "$WORK" || exit 3
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader 2>/dev/null
s=$(date +%s)
if [ -n "${CASE_DIR:-}" ]; then
  rm -rf case && cp -r "$CASE_DIR" case
else
  $PY -m sphdem.validation.cases.overflow.geometry --config "$CONFIG" --out case --device "$DEV" --counts \
    2>&1 | grep -v '^Module\|^ \|^Warp' | tail -8
fi
echo "geometry $(( $(date +%s) - s )) s"; ls case/*.toml || exit 3
for m in $RUNS; do
  f=case/overflow_${CONFIG}_$m.toml
  sed -i "s/^end_time = .*/end_time = $END/" "$f"
  l=$(left); echo "== $m to $END s, $l s left"; [ "$l" -gt 30 ] || break
  s=$(date +%s)
  timeout $(( l - 20 )) $PY -m sphdem run "$f" --device "$DEV" --out "out/$m" --force > "$m.log" 2>&1
  echo "rc $? wall $(( $(date +%s) - s )) s"; tail -n 3 "$m.log"
done
# A run cut short still leaves its flushed frames: the report reads what is there.
if [ -d out/permeable ] && [ -d out/impermeable ]; then
  $PY -m sphdem.validation.cases.overflow.report out/permeable --compare out/impermeable \
    --times 0 "$END" 2>&1 | tail -n 25
fi
for m in $RUNS; do
  [ -d "out/$m" ] && [ ! -d "out/$m/report" ] && \
    $PY -m sphdem.validation.cases.overflow.report "out/$m" --times 0 "$END" 2>&1 | tail -n 6
done
[ -n "${PACK:-}" ] && tar -cJf "$PACK" ./*.log $(ls -d out/*/report out/*/probes.csv 2>/dev/null)
echo "script $(( $(date +%s) - t0 )) s"
