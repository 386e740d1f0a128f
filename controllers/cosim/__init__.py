"""Co-simulation: `plants` (the plant interface and the rigid ODE), `fmu_plant` (the FMU through
fmpy), `fmi` (FMI helpers), `master` (the fixed-step loop and its CSV) and `build` (the FMU file,
built by build_fmu.py when stale)."""
