"""The benchmarks: scripts in this folder, one entry point (`python -m benchmarks`, __main__.py),
shared pieces in common.py, results in results/ (every file stamped with the model sources it
was measured on; see common.py)."""
