//! Optional real-time scheduling of the control cycle thread (`[cycle] realtime_priority`,
//! `cpu_affinity`, `lock_memory`), through `thread-priority` (SCHED_FIFO) and `nix`
//! (`sched_setaffinity`, `mlockall`). Each is best effort: when the OS refuses (no
//! CAP_SYS_NICE, no LimitRTPRIO/LimitMEMLOCK, a CPU outside the cgroup), one warning names
//! the setting and the cycle runs with normal scheduling.

use crate::settings::CycleSettings;

/// What was applied, for the start-up log line and the bench.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Applied {
    /// SCHED_FIFO priority in force (0 = normal scheduling).
    pub priority: u8,
    /// The CPUs the thread is pinned to (empty = not pinned).
    pub cpus: Vec<usize>,
    /// Memory locked.
    pub memory_locked: bool,
}

/// Applies the settings to the calling thread (and `mlockall` to the process).
pub fn apply_to_current_thread(cycle: &CycleSettings) -> Applied {
    let mut applied = Applied::default();
    if cycle.lock_memory {
        use nix::sys::mman::{mlockall, MlockAllFlags};
        match mlockall(MlockAllFlags::MCL_CURRENT | MlockAllFlags::MCL_FUTURE) {
            Ok(()) => applied.memory_locked = true,
            Err(e) => tracing::warn!(
                error = %e,
                "cycle.lock_memory: mlockall refused (LimitMEMLOCK=infinity in the unit?); memory not locked"
            ),
        }
    }
    if !cycle.cpu_affinity.is_empty() {
        use nix::sched::{sched_setaffinity, CpuSet};
        use nix::unistd::Pid;
        let mut set = CpuSet::new();
        let fill = cycle.cpu_affinity.iter().try_for_each(|&c| set.set(c));
        match fill.and_then(|()| sched_setaffinity(Pid::from_raw(0), &set)) {
            Ok(()) => applied.cpus.clone_from(&cycle.cpu_affinity),
            Err(e) => tracing::warn!(
                error = %e,
                cpus = ?cycle.cpu_affinity,
                "cycle.cpu_affinity: refused by the OS; the cycle thread runs on any CPU"
            ),
        }
    }
    if cycle.realtime_priority > 0 {
        use thread_priority::{
            set_thread_priority_and_policy, thread_native_id, RealtimeThreadSchedulePolicy,
            ThreadPriority, ThreadPriorityValue, ThreadSchedulePolicy,
        };
        let result = ThreadPriorityValue::try_from(cycle.realtime_priority)
            .map_err(|_| thread_priority::Error::Priority("not a priority 1..99"))
            .and_then(|v| {
                set_thread_priority_and_policy(
                    thread_native_id(),
                    ThreadPriority::Crossplatform(v),
                    ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
                )
            });
        match result {
            Ok(()) => applied.priority = cycle.realtime_priority,
            Err(e) => tracing::warn!(
                error = ?e,
                priority = cycle.realtime_priority,
                "cycle.realtime_priority: SCHED_FIFO refused (CAP_SYS_NICE or LimitRTPRIO needed, see deploy/systemd/antisway.service.d/realtime.conf.example); normal scheduling"
            ),
        }
    }
    applied
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_requested_nothing_applied() {
        let applied = std::thread::spawn(|| apply_to_current_thread(&CycleSettings::default()))
            .join()
            .unwrap();
        assert_eq!(applied, Applied::default());
    }

    /// On a thread of its own (so the test runner's threads keep their scheduling): either
    /// the OS grants SCHED_FIFO and it is in force, or it refuses and nothing is claimed.
    #[test]
    fn fifo_is_applied_or_refused_and_reported_as_such() {
        let cycle = CycleSettings {
            realtime_priority: 10,
            cpu_affinity: vec![0],
            ..CycleSettings::default()
        };
        let (applied, policy) = std::thread::spawn(move || {
            let a = apply_to_current_thread(&cycle);
            let p = thread_priority::thread_schedule_policy().ok();
            (a, p)
        })
        .join()
        .unwrap();
        use thread_priority::{RealtimeThreadSchedulePolicy, ThreadSchedulePolicy};
        let fifo = policy
            == Some(ThreadSchedulePolicy::Realtime(
                RealtimeThreadSchedulePolicy::Fifo,
            ));
        assert_eq!(applied.priority == 10, fifo, "{applied:?} {policy:?}");
        assert!(applied.cpus.is_empty() || applied.cpus == vec![0]);
    }
}
