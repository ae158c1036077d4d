//! CPU clocks for the benches' time splits: this thread's, another
//! process's (a JSBSim host's, by pid), in seconds with the kernel's
//! nanosecond resolution (`clock_gettime(2)` on `CLOCK_THREAD_CPUTIME_ID`
//! and on the clock `clock_getcpuclockid(3)` names for the process), and
//! the exited children's that this process waited for (`getrusage(2)`,
//! microseconds). None where the kernel refuses (the process gone).

/// CPU time of the calling thread, s.
pub fn thread_cpu_s() -> Option<f64> {
    clock_s(libc::CLOCK_THREAD_CPUTIME_ID)
}

/// CPU time of process `pid` (all its threads), s.
pub fn process_cpu_s(pid: u32) -> Option<f64> {
    let pid = libc::pid_t::try_from(pid).ok()?;
    let mut clock: libc::clockid_t = 0;
    // SAFETY: `clock` is a valid out-pointer for the call's duration.
    let got = unsafe { libc::clock_getcpuclockid(pid, &mut clock) };
    if got != 0 {
        return None;
    }
    clock_s(clock)
}

/// User and system CPU time of this process's children that exited and
/// were waited for, s.
pub fn children_cpu_s() -> Option<f64> {
    // SAFETY: an all-zero rusage is a valid value of the plain C struct.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: `usage` is a valid out-pointer for the call's duration.
    let got = unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut usage) };
    let s = |t: libc::timeval| t.tv_sec as f64 + 1e-6 * t.tv_usec as f64;
    (got == 0).then(|| s(usage.ru_utime) + s(usage.ru_stime))
}

fn clock_s(clock: libc::clockid_t) -> Option<f64> {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid out-pointer for the call's duration.
    let got = unsafe { libc::clock_gettime(clock, &mut t) };
    (got == 0).then_some(t.tv_sec as f64 + 1e-9 * t.tv_nsec as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clocks_count_work_done_and_refuse_no_process() {
        let start = std::time::Instant::now();
        let (t0, p0) = (
            thread_cpu_s().unwrap(),
            process_cpu_s(std::process::id()).unwrap(),
        );
        // Busy work the optimizer cannot drop, for 10 ms of wall time.
        let mut x = 0u64;
        while start.elapsed().as_millis() < 10 {
            x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
        }
        let (t1, p1) = (
            thread_cpu_s().unwrap(),
            process_cpu_s(std::process::id()).unwrap(),
        );
        let wall_s = start.elapsed().as_secs_f64();
        // One thread's CPU time is some of the wall time, never more; the
        // process's (every thread's) is at least the thread's.
        assert!(t1 > t0 && t1 - t0 <= wall_s, "{t0} {t1} {wall_s}");
        // (less the few microseconds between reading the two clocks).
        assert!(p1 - p0 >= t1 - t0 - 1e-5, "{p0} {p1}");
        assert!(children_cpu_s().is_some_and(|c| c >= 0.0));
        // Pids are below the kernel's pid_max: no process has that one.
        let pid_max: u32 = std::fs::read_to_string("/proc/sys/kernel/pid_max")
            .unwrap()
            .trim()
            .parse()
            .unwrap();
        assert_eq!(process_cpu_s(pid_max), None);
    }
}
