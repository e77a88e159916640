"""Layer 5: the batched design engine: sweep files, samplers, sharded resumable sweeps, rankings."""
