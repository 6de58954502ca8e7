"""What a run's result says: filters and signals read part by part, metrics (shift quality, energy
account, drive cycles), driveability events and their grades, performance figures, the summary,
result files, MDF4, comparisons and golden traces.
"""
