"""Benchmarks: the core's speed against its error (speed), batch throughput (batch), fog culling
(fog) and the render engine (engine). Each writes its tables where the README or docs/ show them."""
