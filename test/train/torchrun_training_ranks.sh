#!/usr/bin/env bash
# torchrun_training_ranks.sh TRAINER_TEST [TORCHRUN]
# The trainer's ranks as processes of the real torchrun (TrainerChild tests of trainer_test.cpp):
# - Trainer.ARankWithNonFiniteActivationsMakesEveryRankSkipTheSameSteps: two ranks train 4 steps
#   with rank 1's activations poisoned at steps 2 and 3, then two ranks with both losses non-finite
#   at those steps (the reference); neither launch may hang (a timeout each), and both ranks of the
#   first end bit for bit where the reference's end, with the same skipped steps;
# - each rank draws its own randomness at every step (a third launch records the draws).
set -uo pipefail
binary="$1"
torchrun="${2:-torchrun}"  # the torchrun of the libtorch the binary links
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
export OMP_NUM_THREADS=1
failed=0
for mode in poison reference draws; do
  # Debian's torchrun 1.13 needs non-zero --redirects/--tee under Python 3.11.
  ENDODDC_TRAINER_CHILD="$mode" ENDODDC_TRAINER_CHILD_OUT="$work/$mode" timeout 300 \
    "$torchrun" --standalone --nnodes 1 --nproc_per_node 2 --redirects 2 --tee 1 --log_dir "$work/logs_$mode" \
    --no_python "$binary" --gtest_filter=TrainerChild.RunsARankOfATorchrunLaunch >"$work/$mode.log" 2>&1
  status=$?
  passed="$(grep -c "\[  PASSED  \] 1 test" "$work/$mode.log")"
  if [ "$status" -ne 0 ] || [ "$passed" -ne 2 ]; then
    echo "FAIL: the $mode launch (exit $status$([ "$status" -eq 124 ] && echo ': timed out, a hang'), $passed ranks passed)"
    tail -n 40 "$work/$mode.log"
    failed=1
  else
    echo "torchrun, $mode: 2 ranks finished"
  fi
done
[ "$failed" -eq 0 ] || exit 1
ENDODDC_TRAINER_COMPARE="$work" "$binary" \
  --gtest_filter='TrainerChild.ThePoisonedLaunchEndsWhereTheReferenceEnds:TrainerChild.EveryRankDrawsItsOwnRandomness' \
  | tee "$work/compare.log"
[ "${PIPESTATUS[0]}" -eq 0 ] && grep -q "\[  PASSED  \] 2 tests" "$work/compare.log"
