"""Batches and their results: batch files, the crash-safe results file, summaries, and saved runs
with rerun.

Here: batchfile, saved, store, summary.
"""
