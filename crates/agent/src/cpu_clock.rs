//! CPU time of the calling thread, for the phase timers (Linux: `/proc/thread-self/schedstat`,
//! nanoseconds, updated by the scheduler at least every tick; `None` elsewhere). Only for
//! reports: no result depends on it.

/// Seconds of CPU the calling thread has run, or `None` where the OS does not say.
pub(crate) fn thread_cpu_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns as f64 * 1e-9)
}

/// CPU seconds `f` took on the calling thread (0 where unknown), with its result.
pub(crate) fn timed<R>(f: impl FnOnce() -> R) -> (R, f64) {
    let t0 = thread_cpu_s();
    let r = f();
    let dt = t0.zip(thread_cpu_s()).map_or(0.0, |(a, b)| b - a);
    (r, dt)
}
