#!/usr/bin/env bash
# The README's test command on fresh clones of a checkout, RUNS times one after the other, while a CPU-bound job
# (BUSY busy processes) runs beside them.  Each clone gets a fresh venv; ../shared is linked beside it.
#
#   bash benchmarks/suite_beside_load.sh [RUNS=2] [BUSY=2]
#
# Writes WORK/log (start, end, exit code, seconds and load of each run) and WORK/pytest<i>.log, WORK a new
# temporary folder that it prints.
set -u
runs="${1:-2}"
busy="${2:-2}"
repo="$(cd "$(dirname "$0")/.." && pwd)"
shared="$(cd "$repo/../shared" && pwd)"
work="$(mktemp -d "${TMPDIR:-/tmp}/coverplan-busy-XXXXXX")"
echo "$work"
python3 -c "
import multiprocessing as mp, time
def spin():
    while True:
        pass
if __name__ == '__main__':
    for _ in range($busy):
        mp.Process(target=spin, daemon=True).start()
    time.sleep(10**6)
" &
spin=$!
trap 'kill $spin 2>/dev/null' EXIT
for i in $(seq 1 "$runs"); do
  mkdir -p "$work/run$i" && ln -sfn "$shared" "$work/run$i/shared" && git clone -q "$repo" "$work/run$i/main"
  python3 -m venv "$work/venv$i"
  echo "run $i start $(date -u +%T) $(uptime)" >> "$work/log"
  s=$(date +%s)
  (cd "$work/run$i/main" && . "$work/venv$i/bin/activate" \
    && python3 -m pip install -q -e '.[test]' > "$work/pip$i.log" 2>&1 \
    && python3 -m pytest -q -n 2 > "$work/pytest$i.log" 2>&1)
  rc=$?
  echo "run $i end $(date -u +%T) rc=$rc seconds=$(( $(date +%s) - s )) $(uptime)" >> "$work/log"
done
cat "$work/log"
