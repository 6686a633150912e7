#!/usr/bin/env bash
# The whole job on the simulated cell: install the dependencies, build, start tfcal-simcell (world
# config/simcell.toml) and tfcald (config/tfcald-sim.toml, store in a temporary folder), run a full
# calibration with a live progress line, print the calibrated tool beside the cell's hidden truth,
# the Figure 8 summary and the verification gain, then stop both processes.
#   scripts/run-example.sh [--routine fused|tof] [--points N] [--time-scale S] [--exact-arm] [--keep] [--status-load C] [--save-result F]
# --routine: the daemon's default is fused (TOF + peak-ups + edge crossings, the TOF-only solve
# beside it); tof is the seed paper's routine. --points: TOF points (default: the config's, 15 for
# fused and 100 for tof).
# --exact-arm: the simulated arm's true D–H = the nominal one (no absolute-accuracy error), to see
# how much of the error against the hidden truth is the arm's.
# --time-scale: the simulated arm's motion time × S (default 0.05: the run takes about a minute;
# 1 = a real cell's pace). --keep: keep the temporary folder (store, logs, result JSON).
# --status-load C: C clients poll STATUS at 10 Hz during the run (bench/status_load.cpp) and the
# round-trip p50/p99 is printed (docs/performance.md). --save-result F: copy the RESULT JSON to F.
# Ports are ephemeral, so it does not collide with a tfcald or tfcal-simcell already running.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
points=""
routine=""
time_scale=0.05
keep=0
exact_arm=0
status_load=0
save_result=""
while [ $# -gt 0 ]; do
  case "$1" in
    --points) points=$2; shift 2 ;;
    --routine) routine=$2; shift 2 ;;
    --time-scale) time_scale=$2; shift 2 ;;
    --keep) keep=1; shift ;;
    --exact-arm) exact_arm=1; shift ;;
    --status-load) status_load=$2; shift 2 ;;
    --save-result) save_result=$(realpath -m "$2"); shift 2 ;;
    *) echo "usage: $0 [--routine fused|tof] [--points N] [--time-scale S] [--exact-arm] [--keep] [--status-load C] [--save-result F]" >&2; exit 2 ;;
  esac
done

./scripts/install-deps.sh
cmake -S . -B build -G Ninja >/dev/null
targets=(tfcal tfcald tfcal-simcell)
if [ "$status_load" != 0 ]; then
  cmake -S . -B build -DTFCAL_BUILD_BENCH=ON >/dev/null
  targets+=(tfcal_status_load)
fi
cmake --build build -j "$(nproc)" --target "${targets[@]}"

work=$(mktemp -d "${TMPDIR:-/tmp}/tfcal-example.XXXXXX")
sim_pid="" daemon_pid="" load_pid=""
cleanup() {
  [ -n "$load_pid" ] && kill -TERM "$load_pid" 2>/dev/null && wait "$load_pid" 2>/dev/null || true
  [ -n "$daemon_pid" ] && kill -TERM "$daemon_pid" 2>/dev/null && wait "$daemon_pid" 2>/dev/null || true
  [ -n "$sim_pid" ] && kill -TERM "$sim_pid" 2>/dev/null && wait "$sim_pid" 2>/dev/null || true
  if [ "$keep" = 1 ]; then echo "kept $work"; else rm -rf "$work"; fi
}
trap cleanup EXIT

# set_key FILE SECTION KEY VALUE: replace KEY's value inside [SECTION] of a TOML file.
set_key() {
  awk -v sec="[$2]" -v key="$3" -v val="$4" '
    /^\[/ { cur = $1 }
    cur == sec && $1 == key && $2 == "=" { print key " = " val; next }
    { print }' "$1" > "$1.tmp" && mv "$1.tmp" "$1"
}

# wait_for FILE PATTERN SECONDS PID: wait until FILE has a line matching PATTERN.
wait_for() {
  for _ in $(seq 1 $(( $3 * 10 ))); do
    if grep -q "$2" "$1" 2>/dev/null; then return 0; fi
    if ! kill -0 "$4" 2>/dev/null; then return 1; fi
    sleep 0.1
  done
  return 1
}

# The simulated cell: the shipped world, its arm sped up, the pulser pty linked into $work.
cp config/simcell.toml "$work/world.toml"
set_key "$work/world.toml" pulser table "\"$root/config/pulser_5077pr.toml\""
set_key "$work/world.toml" pulser link "\"$work/pulser\""
set_key "$work/world.toml" robot time_scale "$time_scale"
if [ "$exact_arm" = 1 ]; then
  set_key "$work/world.toml" robot dh_length_sigma_mm 0.0
  set_key "$work/world.toml" robot dh_angle_sigma_deg 0.0
fi
./build/sim/tfcal-simcell --world "$work/world.toml" --modbus-port 0 --scpi-port 0 \
  --truth "$work/truth.json" > "$work/simcell.out" 2> "$work/simcell.log" &
sim_pid=$!
if ! wait_for "$work/simcell.out" '^ready ' 20 "$sim_pid"; then
  echo "tfcal-simcell did not start:" >&2; cat "$work/simcell.log" >&2; exit 1
fi
ready=$(grep '^ready ' "$work/simcell.out")
modbus=$(sed -n 's/.*modbus=\([0-9]*\).*/\1/p' <<<"$ready")
scpi=$(sed -n 's/.*scpi=\([0-9]*\).*/\1/p' <<<"$ready")
echo "tfcal-simcell: $ready"

# The daemon: the shipped simulation config with these endpoints and a temporary store.
cp config/tfcald-sim.toml "$work/tfcald.toml"
set_key "$work/tfcald.toml" robot port "$modbus"
set_key "$work/tfcald.toml" digitizer port "$scpi"
set_key "$work/tfcald.toml" pulser config_file "\"$root/config/pulser_5077pr.toml\""
set_key "$work/tfcald.toml" pulser device_override "\"$work/pulser\""
set_key "$work/tfcald.toml" store database "\"$work/tfcal.db\""
set_key "$work/tfcald.toml" server port 0
./build/daemon/tfcald --config "$work/tfcald.toml" > "$work/tfcald.out" 2> "$work/tfcald.log" &
daemon_pid=$!
if ! wait_for "$work/tfcald.out" '^tfcald ready ' 20 "$daemon_pid"; then
  echo "tfcald did not start:" >&2; cat "$work/tfcald.log" >&2; exit 1
fi
port=$(sed -n 's/^tfcald ready port=\([0-9]*\).*/\1/p' "$work/tfcald.out")
echo "tfcald: serving on 127.0.0.1:$port (log: $work/tfcald.log)"

if [ "$status_load" != 0 ]; then
  ./build/bench/tfcal_status_load --port "$port" --clients "$status_load" --hz 10 > "$work/load.out" &
  load_pid=$!
  sleep 1
fi
start=$(date +%s.%N)
status=0
start_args=(--port "$port" --wait)
[ -n "$points" ] && start_args+=(--points "$points")
[ -n "$routine" ] && start_args+=(--routine "$routine")
./build/cli/tfcal start "${start_args[@]}" || status=$?
end=$(date +%s.%N)
if [ -n "$load_pid" ]; then
  kill -TERM "$load_pid"; wait "$load_pid" || true; load_pid=""
  cat "$work/load.out"
fi
if [ "$status" -ne 0 ]; then
  echo "the run did not end 'done' (exit $status); tfcald's log:" >&2
  tail -n 30 "$work/tfcald.log" >&2
  keep=1
  exit 1
fi
./build/cli/tfcal result --port "$port" --json > "$work/result.json"
[ -n "$save_result" ] && cp "$work/result.json" "$save_result"

python3 - "$work/result.json" "$work/truth.json" "$start" "$end" "$time_scale" "$exact_arm" <<'PY'
import json, math, sys
r = json.load(open(sys.argv[1])); t = json.load(open(sys.argv[2]))
wall = float(sys.argv[4]) - float(sys.argv[3]); scale = float(sys.argv[5])
nan = float("nan")
def unit(v):
    n = math.sqrt(sum(x * x for x in v)); return [x / n for x in v]
def angle_deg(a, b):
    return math.degrees(math.acos(max(-1.0, min(1.0, sum(x * y for x, y in zip(unit(a), unit(b)))))))
truth_tcp, truth_axis = t["tcp_mm"], unit(t["axis"])
def show(name, o):
    tcp, sig = o["tcp_mm"], o.get("tcp_sigma_mm", [nan] * 3)
    axis, asig = unit(o["axis"]), o.get("axis_sigma_deg", nan)
    print(f"\n{name}")
    print(f"{'':12}{'calibrated':>12}{'truth':>12}{'error':>10}{'sigma':>9}{'|err|/sigma':>12}")
    for i, c in enumerate("xyz"):
        e = tcp[i] - truth_tcp[i]
        print(f"tcp {c} [mm]  {tcp[i]:12.4f}{truth_tcp[i]:12.4f}{e:10.4f}{sig[i]:9.4f}{abs(e) / sig[i]:12.1f}")
    for i, c in enumerate("xyz"):
        print(f"axis {c}      {axis[i]:12.6f}{truth_axis[i]:12.6f}{axis[i] - truth_axis[i]:10.6f}")
    ang = angle_deg(axis, truth_axis)
    print(f"axis angle error {ang:.4f} deg, reported sigma {asig:.4f} deg ({ang / asig:.1f} sigma); "
          f"TCP error {math.dist(tcp, truth_tcp):.4f} mm")
est = r.get("estimator", "tof_only")
acq = r.get("acquisition", {}).get("records", {})
print()
print(f"run {r.get('run_id', '?')}: estimator {est}; records " +
      ", ".join(f"{k} {v}" for k, v in sorted(acq.items())))
if est == "fused":
    f = r.get("fused", {})
    show("fused (TOF + peak-ups + edge crossings): the result", r)
    print(f"  chi2/dof {f.get('chi2', nan):.1f}/{f.get('dof', nan):.0f}, rms TOF {f.get('rms_tof_mm', nan) * 1000:.1f} um, "
          f"peak-up {f.get('rms_peakup_deg', nan):.4f} deg, edge {f.get('rms_edge_mm', nan) * 1000:.1f} um")
    b = r.get("baseline_tof_only")
    if isinstance(b, dict):
        show(f"TOF-only baseline (the seed paper's solve of this run's {b.get('points_used', '?')} TOF records)", b)
else:
    show("TOF-only (the seed paper's routine)", r)
if sys.argv[6] == "1":
    print("\n(exact arm: true D-H = nominal, so the error is the calibration's own: TOF and amplitude "
          "noise, robot repeatability and, for TOF-only, the tilts' weak lateral/axis observability)")
else:
    print("\n(the error includes the simulated arm's absolute-accuracy error: its true D-H differs from "
          "the nominal one that turns joints into the reported poses; --exact-arm removes it, "
          "docs/simcell.md, docs/accuracy.md)")
f8 = r.get("figure8")
if isinstance(f8, list) and f8:
    print("\nFigure 8 (TOF-only solution from the first n TOF points):")
    print(f"  {'n':>4}  {'tcp error':>10}  {'tcp sigma (x,y,z)':>26}  {'axis error':>10}  {'axis sigma':>10}")
    for s in f8:
        p = s.get("tcp_mm", [nan] * 3); ps = s.get("tcp_sigma_mm", [nan] * 3)
        print(f"  {s.get('points', '?'):>4}  {math.dist(p, truth_tcp):8.3f}mm  "
              f"({ps[0]:6.3f},{ps[1]:6.3f},{ps[2]:6.3f}) mm  {angle_deg(s.get('axis', [0, 0, 1]), truth_axis):8.3f}°  "
              f"{s.get('axis_sigma_deg', nan):8.3f}°")
v = r.get("verification")
if isinstance(v, dict) and v.get("gain_db_mean") is not None:
    print(f"\nverification gain: {v['gain_db_mean']:+.2f} dB mean over {len(v.get('points', []))} points "
          f"(echo amplitude at normal incidence aimed with the calibrated tool vs the nominal tool)")
print(f"\nrun time {wall:.1f} s with the simulated arm's time_scale {scale}")
PY
