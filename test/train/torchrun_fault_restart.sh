#!/usr/bin/env bash
# torchrun_fault_restart.sh ENDODDC_TRAIN [TORCHRUN]
# Two-rank endoddc_train launches under the real torchrun in which rank 1 is SIGKILLed in the middle
# of its first epoch, after a checkpoint; torchrun (--max_restarts 1) starts both ranks again and
# they --resume:
# - one out_dir for both ranks (a shared disk): they resume from rank 0's newest checkpoint, and
#   the run ends with model files bit for bit those of an unbroken launch of the same config (the
#   CPU is deterministic; the ranks' draws and the data are functions of the seed, step and rank);
# - an out_dir per rank (local disks: rank 1 has no checkpoint folder of its own): both restarted
#   ranks stop before their first step with the reason, and the launch fails instead of hanging
#   or training from two different steps.
set -uo pipefail
train="$1"
torchrun="${2:-torchrun}"  # the torchrun of the libtorch endoddc_train links
work="$(mktemp -d)"
trap '[ -z "${launch:-}" ] || kill "$launch" 2>/dev/null; rm -rf "$work"' EXIT
export OMP_NUM_THREADS=1

# The tiny preset (diffusion and drop path on: both draw per rank and step) on small synthetic
# frames: 12 steps per epoch and rank, a checkpoint every 2, validation after each epoch.
cat >"$work/config.yaml" <<'EOF'
data: {format: synthetic, points: 100, frames: 24, val_frames: 2, seed: 11, workers: 0, height: 64, width: 96,
       randomize: true, augment: true}
model: tiny
schedule: {warmup_epochs: 1, milestones: [2], gamma: 0.5}
epochs: 2
batch_size: 1
checkpoint_every_steps: 2
keep_checkpoints: 3
seed: 11
threads: 1
EOF
total_steps=24
kill_after_step=5  # the newest checkpoint is then step 4: the restart repeats step 5

launch() {  # launch NAME [OUT]: torchrun in the background; OUT (default $work/NAME) may name $RANK
  local out="${2:-$work/$1}"
  # The ranks' own command: endoddc_train with OUT expanded in the rank's environment.
  printf '#!/usr/bin/env bash\nexec "%s" --config "%s" --out "%s" --resume --quiet\n' \
    "$train" "$work/config.yaml" "$out" >"$work/$1.rank.sh"
  chmod +x "$work/$1.rank.sh"
  # --redirects 2 --tee 2: the ranks' stderr in the agent's output (Debian's torchrun 1.13 needs
  # non-zero values under Python 3.11 and takes no 3). Underscored flags: 1.13 knows no others.
  timeout 300 "$torchrun" --standalone --nnodes 1 --nproc_per_node 2 --max_restarts 1 --monitor_interval 1 \
    --redirects 2 --tee 2 --log_dir "$work/logs_$1" --no_python "$work/$1.rank.sh" >"$work/$1.log" 2>&1 &
  launch=$!
}
steps_logged() { [ -f "$1/train_log.csv" ] && echo $(($(wc -l <"$1/train_log.csv") - 1)) || echo 0; }
rank_pid() {  # rank_pid OUT RANK: the endoddc_train process of that rank writing to OUT
  local pid
  for pid in $(pgrep -x endoddc_train); do
    grep -qxzF "$1" "/proc/$pid/cmdline" 2>/dev/null || continue
    grep -qxzF "RANK=$2" "/proc/$pid/environ" 2>/dev/null && { echo "$pid"; return; }
  done
}
kill_rank1_mid_epoch() {  # kill_rank1_mid_epoch RANK0_OUT RANK1_OUT: once step $kill_after_step is logged
  for _ in $(seq 1 3000); do
    [ "$(steps_logged "$1")" -ge "$kill_after_step" ] && break
    kill -0 "$launch" 2>/dev/null || fail "the launch ended before rank 1 could be killed"
    sleep 0.05
  done
  local victim logged
  victim="$(rank_pid "$2" 1)"
  [ -n "$victim" ] || fail "no rank 1 process of the launch found"
  logged="$(steps_logged "$1")"
  kill -9 "$victim"
  echo "killed rank 1 (pid $victim) with $logged of $total_steps steps logged"
  [ "$logged" -lt 12 ] || fail "the kill came after the first epoch ($logged steps)"
}
fail() { echo "FAIL: $*"; for f in "$work"/*.log; do echo "== $f"; tail -n 30 "$f"; done; exit 1; }

launch unbroken
wait "$launch" || fail "the unbroken launch exited $?"
[ "$(steps_logged "$work/unbroken")" -eq "$total_steps" ] ||
  fail "the unbroken launch logged $(steps_logged "$work/unbroken") steps"

launch broken
kill_rank1_mid_epoch "$work/broken" "$work/broken"
wait "$launch" || fail "the broken launch exited $? (torchrun did not restart it to the end)"
grep -q "resuming from .*(step [1-9]" "$work/broken.log" || fail "the restarted ranks did not resume from a checkpoint"
grep -q "resuming from" "$work/unbroken.log" && fail "the unbroken launch resumed"
for file in model_last.safetensors model_best.safetensors; do
  cmp "$work/unbroken/$file" "$work/broken/$file" || fail "$file differs from the unbroken launch's"
done
echo "restarted after the kill, resumed at $(grep -o 'resuming from [^ ]* (step [0-9]*' "$work/broken.log" | head -n 1 | grep -o '[0-9]*$'), ended bit for bit as the unbroken launch"

# Local disks: rank 0 writes its checkpoints under local/rank0; rank 1's folder has none.
launch local '$(dirname "$0")/local/rank$RANK'
kill_rank1_mid_epoch "$work/local/rank0" "$work/local/rank1"
wait "$launch"
status=$?
[ "$status" -ne 124 ] || fail "the local-disk launch hung after the restart"
[ "$status" -ne 0 ] || fail "the local-disk launch went on although rank 1 had no checkpoint"
grep -q "rank 1 would go on from step 0 but rank 0 from step [1-9]" "$work/local.log" ||
  fail "rank 1 did not stop with the reason"
grep -q "rank(s) would go on from another step than rank 0's" "$work/local.log" || fail "rank 0 did not stop with the reason"
[ ! -d "$work/local/rank1/checkpoints" ] || fail "rank 1 wrote checkpoints"
echo "local disks: both restarted ranks stopped with the reason (exit $status)"
