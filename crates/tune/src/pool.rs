//! The worker pool a `--threads` request gets: every command (the `tautline` subcommands, the
//! sweep's shards, `cargo xtask reproduce`) sizes its rayon pool here.
//!
//! No result depends on the pool's size (the determinism tests compare 1, 2 and 16 threads).
//! What the size changes is the time: a rayon worker out of work scans every other worker's
//! deque, pinning the epoch collector at each steal and walking the list of every thread at one
//! pin in 128, so an idle scan costs the square of the thread count. On 2 cores
//! (`/usr/bin/time cargo xtask reproduce --quick --threads N`): 9.8 s at 2, 12.0 s at 16,
//! 10.6 s at 64, 13.0 s at 256 and 42-72 s at 1024, 78 % of it in
//! `crossbeam_epoch::Global::try_advance` (`perf record -g`). A pool larger than
//! [`oversubscription_cap`] therefore runs at the cap, and the command says so.

/// The fewest threads a pool may always have, whatever the core count.
pub const POOL_FLOOR: usize = 64;

/// Threads per core a pool may have beyond [`POOL_FLOOR`] on a machine with many cores.
pub const POOL_PER_CORE: usize = 8;

/// The largest pool worth running on `cores` cores: `max(POOL_FLOOR, POOL_PER_CORE * cores)`.
#[must_use]
pub fn oversubscription_cap(cores: usize) -> usize {
    POOL_FLOOR.max(POOL_PER_CORE.saturating_mul(cores))
}

/// The pool's size for a request of `requested` threads on `cores` cores: the request up to
/// [`oversubscription_cap`], and at least one thread.
#[must_use]
pub fn pool_threads(requested: usize, cores: usize) -> usize {
    requested.min(oversubscription_cap(cores)).max(1)
}

/// This machine's cores as the standard library reports them (1 when it cannot tell).
#[must_use]
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, std::num::NonZero::get)
}

/// The note a command prints when the pool runs fewer threads than asked for, or `None`.
#[must_use]
pub fn capped_note(requested: usize, cores: usize) -> Option<String> {
    let used = pool_threads(requested, cores);
    (used < requested).then(|| {
        format!(
            "--threads {requested}: running {used} worker threads on this machine's {cores} \
             core{}; more only contend for them (the results do not depend on the count)",
            if cores == 1 { "" } else { "s" }
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_request_within_the_cap_is_kept_and_one_beyond_runs_at_the_cap() {
        assert_eq!(pool_threads(1, 2), 1);
        assert_eq!(pool_threads(16, 2), 16);
        assert_eq!(pool_threads(64, 2), 64);
        assert_eq!(pool_threads(65, 2), 64);
        assert_eq!(pool_threads(1024, 2), 64);
        assert_eq!(pool_threads(1024, 32), 256);
        assert_eq!(pool_threads(1024, 128), 1024);
        assert_eq!(pool_threads(0, 2), 1);
        assert_eq!(oversubscription_cap(usize::MAX), usize::MAX);
    }

    #[test]
    fn the_note_names_the_request_the_pool_and_the_cores() {
        assert_eq!(capped_note(64, 2), None);
        let note = capped_note(1024, 2).unwrap();
        assert!(
            note.contains("--threads 1024")
                && note.contains("running 64")
                && note.contains("2 cores"),
            "{note}"
        );
        assert!(capped_note(100, 1).unwrap().contains("1 core;"));
    }
}
