#!/usr/bin/env bash
# Every validation study in the order of issue 5, two single-threaded cases at a time.
# About two hours on a 2-core machine; each study skips runs that are already done.
set -u
cd "$(dirname "$0")"
for study in onset conduction heat_transport square_box convergence thesis_plumes; do
    echo "== $study $(date +%T)"
    python "$study.py" --workers "${WORKERS:-2}" || echo "!! $study failed"
done
