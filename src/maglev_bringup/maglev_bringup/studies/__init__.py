"""Studies over many runs: sweeps, comparisons, benchmarks, soaks and the two-host harness."""
