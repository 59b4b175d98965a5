"""Development tools (not part of the product): fuzzer, benchmarks, sweep, cross-check, derivation."""
