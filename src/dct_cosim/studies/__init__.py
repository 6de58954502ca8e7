"""Many runs: where they are done (`executors`), what they are fitted to (`targets`), sweeps,
calibration, random drives and the CI comparison suites (`suites`).
"""
