"""Benchmarks (``rcast bench``): throughput, compile time, memory, roofline, CPU baselines."""
