#!/usr/bin/env bash
# How many compile jobs a build runs: ENDODDC_JOBS when set, else every core. Sourced.
# GNU nproc answers OMP_NUM_THREADS (and OMP_THREAD_LIMIT) when they are set, and the test scripts
# set OMP_NUM_THREADS=1 to keep libtorch's thread pool small; a build after that would run one job.
#   endoddc_build_jobs    prints the count
endoddc_build_jobs() {
  if [ -n "${ENDODDC_JOBS:-}" ]; then
    echo "$ENDODDC_JOBS"
  else
    env -u OMP_NUM_THREADS -u OMP_THREAD_LIMIT nproc
  fi
}
