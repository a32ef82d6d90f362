//! `latency-bench`: not written yet (the latency-bench issue). Until it is, say so
//! instead of printing nothing and passing for a benchmark.

fn main() {
    eprintln!(
        "latency-bench: not implemented yet. The controller's own loop timing (wake-up \
         lateness, compute time, state age, deadline misses) is measured today: run \
         `vessel launch config/missions/circle-realtime.toml` and read its summary."
    );
    std::process::exit(2);
}
