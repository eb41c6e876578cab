# Decoder throughput (MB/s) and call-to-last-byte latency on a pty for the serial PTZ drivers.
ptzcal_add_benchmark(bench_drivers_serial
  SRCS decoder_bench.cpp
  DEPS ptzcal_drivers_pelco_d ptzcal_drivers_visca)
