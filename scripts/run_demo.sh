#!/usr/bin/env bash
# The first thing to run: installs what is missing, builds endoddc, writes a demo bag from a
# synthetic colon sequence the shipped model never saw, replays it through the nodelet (the shipped
# model on the CPU, as launch/replay.launch runs it on a robot), records the outputs, evaluates the
# recorded depth against the bag's ground truth beside the classical baselines, and prints a report.
#   scripts/run_demo.sh [--rviz] [--no-build]
# Exits non-zero when an output is missing, fewer than half of the frames were completed and
# evaluated, or the recorded depth is worse than a baseline.
# ENDODDC_DEMO_FRAMES (default 60) and ENDODDC_DEMO_RATE (playback rate, default 0.4: 4 frames/s,
# what the 2-core CPU sustains at 256x320) size the run; it writes to ENDODDC_DEMO_OUT (build/demo).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${ENDODDC_BUILD_DIR:-$root/build}"
frames="${ENDODDC_DEMO_FRAMES:-60}"
rate="${ENDODDC_DEMO_RATE:-0.4}"
rviz=false
do_build=true
for arg in "$@"; do
  case "$arg" in
    --rviz) rviz=true ;;
    --no-build) do_build=false ;;
    *) echo "usage: $0 [--rviz] [--no-build]" >&2; exit 2 ;;
  esac
done

if $do_build; then
  # shellcheck source=scripts/install_deps.sh
  source "$root/scripts/install_deps.sh"
  endoddc_install_deps
  # shellcheck source=scripts/build_jobs.sh
  source "$root/scripts/build_jobs.sh"
  export PATH="/usr/bin:$PATH"
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DPYTHON_EXECUTABLE=/usr/bin/python3 \
    -DPython3_EXECUTABLE=/usr/bin/python3 ${ENDODDC_CMAKE_ARGS:-} >/dev/null
  cmake --build "$build" -j "$(endoddc_build_jobs)" --target endoddc_nodelet endoddc_synth_bag endoddc_evaluate_bag
fi
# shellcheck source=scripts/build_layout.sh
source "$root/scripts/build_layout.sh"
endoddc_load_layout "$build"
bin="$ENDODDC_TOOLS_DIR"
out="${ENDODDC_DEMO_OUT:-$build/demo}"
rm -rf "$out"
mkdir -p "$out"
started=$(date +%s)

echo "== 1/4 a demo bag: $frames frames of an unseen synthetic colon sequence (256x320, 10 Hz, 500 sparse points)"
"$bin/endoddc_synth_bag" --out "$out/demo.bag" --frames "$frames" --seed 1000 --rate 10 --quiet

echo "== 2/4 replaying it through the nodelet at $rate x (launch/replay.launch, rviz: $rviz)"
# shellcheck source=scripts/ros_session.sh
source "$root/scripts/ros_session.sh"
ros_session_start "$build"
rosparam set use_sim_time true
# rosbag's C++ recorder itself (Debian's `rosbag record` wrapper prints a traceback on SIGINT).
recorder=/usr/lib/rosbag/record
[ -x "$recorder" ] || recorder="rosbag record"
ros_session_spawn $recorder -q -O "$out/outputs.bag" /dense_depth/image_rect /dense_depth/camera_info \
  /dense_depth/points /endoddc/stats __name:=demo_recorder >"$out/record.log" 2>&1
recorder_pid=$ros_session_last_pid
replay_started=$(date +%s%N)
roslaunch --wait endoddc replay.launch bag:="$out/demo.bag" rate:="$rate" rviz:="$rviz" >"$out/replay.log" 2>&1 || {
  echo "the replay failed (see $out/replay.log)" >&2
  exit 1
}
replay_ms=$(( ($(date +%s%N) - replay_started) / 1000000 ))
kill -INT "$recorder_pid"
wait "$recorder_pid" 2>/dev/null || true
ros_session_stop

echo "== 3/4 evaluating the recorded depth against the ground truth"
"$bin/endoddc_evaluate_bag" --bag "$out/demo.bag" --recorded "$out/outputs.bag" --out "$out/eval" --panels 2 \
  --quiet | tee "$out/evaluation.txt"

echo "== 4/4 report"
python3 - "$out" "$replay_ms" "$frames" <<'PY'
import json, sys
import rosbag
out, replay_s, bag_frames = sys.argv[1], float(sys.argv[2]) / 1000.0, int(sys.argv[3])
# The gate judges a replay, not a handful of frames: at this rate the nodelet keeps up, so at least
# half of the bag's frames must have been completed, recorded and evaluated.
min_frames = max(1, bag_frames // 2)
counts, total, pipeline, stages, last = {}, [], [], {}, None
with rosbag.Bag(out + "/outputs.bag") as bag:
    for topic, msg, _ in bag.read_messages():
        counts[topic] = counts.get(topic, 0) + 1
        if topic == "/endoddc/stats":
            total.append(msg.latency_total_ms)
            pipeline.append(msg.latency_pipeline_ms)
            for s in ("backbone", "gru", "diffusion", "spn"):
                stages.setdefault(s, []).append(getattr(msg, "latency_%s_ms" % s))
            last = msg
def median(v):
    v = sorted(v)
    return v[len(v) // 2] if v else float("nan")
summary = json.load(open(out + "/eval/summary.json"))
missing = [t for t in ("/dense_depth/image_rect", "/dense_depth/camera_info", "/dense_depth/points", "/endoddc/stats")
           if counts.get(t, 0) == 0]
print("outputs recorded: " + ", ".join("%s %d" % (t, counts.get(t, 0)) for t in sorted(counts)))
if last is not None:
    print("nodelet: model %s on %s; %d frames received, %d completed, %d dropped (latest wins), %d rejected"
          % (last.model, last.device, last.frames_received, last.frames_processed, last.frames_dropped,
             last.frames_rejected))
    print("latency: %.0f ms median end to end, %.0f ms in the pipeline (%s); %.2f frames/s over the %.0f s replay"
          % (median(total), median(pipeline), ", ".join("%s %.0f" % (s, median(v)) for s, v in stages.items()),
             counts.get("/dense_depth/image_rect", 0) / replay_s, replay_s))
rmse, mae = summary["rmse_mm"], summary["mae_mm"]
print("recorded depth vs ground truth over %d frames: RMSE %.2f mm, MAE %.2f mm, delta1 %.3f"
      % (summary["frames"], rmse, mae, summary["delta1"]))
worse = []
for name, b in summary["baselines"].items():
    print("  %-8s RMSE %.2f mm, MAE %.2f mm  (model better by %.0f %% in RMSE)"
          % (name, b["rmse_mm"], b["mae_mm"], 100 * (1 - rmse / b["rmse_mm"])))
    if rmse >= b["rmse_mm"]:
        worse.append(name)
print("plots: %s/eval/metrics_over_time.png, %s/eval/error_strip.png, panels in %s/eval/panels/" % (out, out, out))
if missing:
    sys.exit("FAILED: no message on " + ", ".join(missing))
if summary["frames"] < min_frames:
    sys.exit("FAILED: %d of the bag's %d frames evaluated, at least %d needed" % (summary["frames"], bag_frames,
                                                                                 min_frames))
if worse:
    sys.exit("FAILED: the recorded depth is not better than " + ", ".join(worse))
PY
echo "demo finished in $(( $(date +%s) - started )) s (after the build)"
