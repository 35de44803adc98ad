#!/usr/bin/env bash
# torchrun_launch_modes.sh DISTRIBUTED_TEST [TORCHRUN]
# Two ranks of DistributedChild (test/train/distributed_test.cpp: a gradient all-reduce, a
# parameter broadcast, a barrier) under the real torchrun, in each of its launch modes:
#   --standalone; static two-node (two torchrun agents, --nnodes 2 --node_rank N --master_addr,
#   whose agent store already serves MASTER_PORT); c10d rendezvous (--rdzv_backend c10d).
# The nodes are two agents on the loopback. Each mode must finish within its timeout.
set -uo pipefail
binary="$1"
torchrun="${2:-torchrun}"  # the torchrun of the libtorch the binary links
export ENDODDC_DISTRIBUTED_CHILD=1 OMP_NUM_THREADS=1
free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
log="$(mktemp -d)"
trap 'rm -rf "$log"' EXIT
# Debian's torchrun 1.13 needs non-zero --redirects/--tee under Python 3.11; --tee keeps the
# ranks' output in each agent's log.
child=(--redirects 2 --tee 1 --log_dir "$log/torchrun" --no_python "$binary"
       --gtest_filter=DistributedChild.AveragesGradientsAsARankOfATorchrunLaunch)
failed=0
check() {  # check MODE STATUS LOG...: the agents exited 0 and both ranks' child test passed
  local mode="$1" status="$2"
  shift 2
  local passed
  passed="$(cat "$@" | grep -c "\[  PASSED  \] 1 test")"
  if [ "$status" -eq 0 ] && [ "$passed" -eq 2 ]; then
    echo "torchrun $mode: 2 ranks passed"
  else
    echo "FAIL: torchrun $mode (exit $status)"
    tail -n 30 "$@"
    failed=1
  fi
}

timeout 180 "$torchrun" --standalone --nnodes 1 --nproc_per_node 2 "${child[@]}" >"$log/standalone.log" 2>&1
check standalone $? "$log/standalone.log"

port="$(free_port)"
for node in 0 1; do
  timeout 180 "$torchrun" --nnodes 2 --node_rank "$node" --nproc_per_node 1 --master_addr 127.0.0.1 \
    --master_port "$port" "${child[@]}" >"$log/static$node.log" 2>&1 &
  pids[node]=$!
done
status=0
for node in 0 1; do wait "${pids[node]}" || status=1; done
check "static two-node (--master_addr, --node_rank)" "$status" "$log/static0.log" "$log/static1.log"

port="$(free_port)"
for node in 0 1; do
  timeout 180 "$torchrun" --nnodes 2 --nproc_per_node 1 --rdzv_backend c10d --rdzv_endpoint "127.0.0.1:$port" \
    --rdzv_id endoddc_test "${child[@]}" >"$log/c10d$node.log" 2>&1 &
  pids[node]=$!
done
status=0
for node in 0 1; do wait "${pids[node]}" || status=1; done
check "c10d rendezvous two-node" "$status" "$log/c10d0.log" "$log/c10d1.log"
exit "$failed"
