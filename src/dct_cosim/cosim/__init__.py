"""The co-simulation: the blocks stepped together (`master`, its compiled loop `master_loop`), the
samples kept (`recording`) and what a run produced (`result.RunResult`).
"""
