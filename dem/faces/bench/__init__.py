"""Benchmarks (``make bench``): throughput in sphere-steps per second, memory, compile time."""
