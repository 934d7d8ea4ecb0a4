#!/usr/bin/env bash
# Every validation study (those of docs/validation.md §1-7 and docs/helium.md), two single-threaded cases at a time,
# with the runs that docs/validation.md quotes. About five hours on a 2-core machine, and
# about ten more for the two high-Ra studies at the end (helium_ra1e6.py, box_ra1e7.py);
# each study skips runs that are already done (pass --runs DIR through RUNS=DIR).
set -u
cd "$(dirname "$0")"
runs=(--runs "${RUNS:-../runs/validation}")
workers=(--workers "${WORKERS:-2}")
run() { echo "== $* $(date +%T)"; python "$@" "${runs[@]}" "${workers[@]}" || echo "!! $1 failed"; }
run onset.py --resolutions 16 24 32 40
run conduction.py
run heat_transport.py
run heat_transport.py --resolution 32 --rayleigh 1e5
run square_box.py
run square_box.py --resolution 48 --rayleigh 1e6 --threads 2  # the time-to-solution run: ends once steady
run square_box.py --resolution 48 --rayleigh 1e6 --from-noise  # the same cell from random noise (§4)
run steady_window.py
run convergence.py
run thesis_plumes.py
run closed_conduction.py
run lattice_conduction.py
run closed_boxes.py
run box_onset.py
run box_onset.py --resolution 12 --aspect-ratios 1
run box_onset.py --resolution 16 --aspect-ratios 1
run three_d.py
run helium_cells.py
run sound_speed.py
run sound_speed_terms.py
run particle_shifting.py
run helium_ra1e6.py
run box_ra1e7.py
echo "== particle_noise.py $(date +%T)"
python particle_noise.py --study-runs "${RUNS:-../runs/validation}"
