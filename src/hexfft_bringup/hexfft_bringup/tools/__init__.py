"""Command-line tools: benchmarks, sweeps, the headless planning loop and the turn response."""
