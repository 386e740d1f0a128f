"""Co-simulation: `plants` (the FMU through fmpy, the rigid ODE), `master` (the fixed-step loop
and its CSV) and `build` (the FMU file, built by build_fmu.py when stale)."""
