//! Worker-thread placement for the CPU backend.
//!
//! On small VMs an idle vCPU can take about a millisecond to pick up a newly woken thread (the
//! scheduler first queues it on the waker's CPU), so the short parallel regions of a training
//! step (e.g. the router's two GRU batch chunks, ~1 ms each) often ran one after the other.
//! Pinning each rayon worker to its own CPU makes a wake-up land on that CPU. Placement never
//! changes results: every parallel reduction in this crate sums in a fixed order.

/// Builds rayon's global pool with one worker per CPU this process may run on (or
/// `RAYON_NUM_THREADS`), worker `i` pinned to the `i`-th allowed CPU. Does nothing and returns
/// `false` when `PHASELORA_PIN_THREADS=0`, off Linux, or when the global pool already exists.
pub fn pin_global_pool() -> bool {
    if std::env::var("PHASELORA_PIN_THREADS").is_ok_and(|v| v == "0") {
        return false;
    }
    let cpus = allowed_cpus();
    if cpus.is_empty() {
        return false;
    }
    let threads = std::env::var("RAYON_NUM_THREADS")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
        .filter(|&n| n > 0)
        .unwrap_or(cpus.len());
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .start_handler(move |i| pin_current(cpus[i % cpus.len()]))
        .build_global()
        .is_ok()
}

#[cfg(target_os = "linux")]
fn allowed_cpus() -> Vec<usize> {
    // SAFETY: `set` is a plain bit set written by the kernel; size matches the type.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Vec::new();
        }
        (0..libc::CPU_SETSIZE as usize)
            .filter(|&c| libc::CPU_ISSET(c, &set))
            .collect()
    }
}

#[cfg(not(target_os = "linux"))]
fn allowed_cpus() -> Vec<usize> {
    Vec::new()
}

#[cfg(target_os = "linux")]
fn pin_current(cpu: usize) {
    // SAFETY: as above; failure only leaves the thread unpinned.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set);
    }
}

#[cfg(not(target_os = "linux"))]
fn pin_current(_: usize) {}
