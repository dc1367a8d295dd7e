//! Why the system refused a real-time setting, and what to configure: from
//! this process's limits (getrlimit), effective capabilities
//! (`/proc/self/status`) and cgroup (`/proc/self/cgroup`).

/// CAP_IPC_LOCK's bit: locking memory past RLIMIT_MEMLOCK.
const CAP_IPC_LOCK: u32 = 14;
/// CAP_SYS_NICE's bit: real-time priorities past RLIMIT_RTPRIO.
const CAP_SYS_NICE: u32 = 23;

#[cfg(target_env = "gnu")]
type Resource = libc::__rlimit_resource_t;
#[cfg(not(target_env = "gnu"))]
type Resource = libc::c_int;

/// Why SCHED_FIFO at `priority` was refused with EPERM: the limit and
/// capability (`ulimit -r`, limits.conf, CAP_SYS_NICE; rtkit does not
/// apply), or, when those allow it, the cgroup's real-time budget.
pub(super) fn fifo_not_permitted(priority: u8) -> String {
    let limit = soft_limit(libc::RLIMIT_RTPRIO);
    let allowed_by_limit = limit.is_none_or(|limit| limit >= u64::from(priority));
    if !(allowed_by_limit || has_capability(CAP_SYS_NICE)) {
        return format!(
            "SCHED_FIFO priority {priority} refused: it needs RLIMIT_RTPRIO of at least {priority} (now {}, \
             `ulimit -r`) or CAP_SYS_NICE. Allow it with `@realtime - rtprio 99` in /etc/security/limits.conf \
             and the user in group realtime (then log in again; LimitRTPRIO=99 in a systemd unit), or \
             `sudo setcap cap_sys_nice+ep` on the binary; rtkit grants real-time only to threads that ask it \
             over D-Bus, which flightstack does not",
            shown(limit)
        );
    }
    format!(
        "SCHED_FIFO priority {priority} refused although RLIMIT_RTPRIO ({}) or CAP_SYS_NICE allows it: the \
         kernel schedules real-time by cgroup (CONFIG_RT_GROUP_SCHED) and this process's cgroup {} has no \
         real-time runtime. Give it one in cpu.rt_runtime_us (cgroup v1: its own and each parent's, within \
         kernel.sched_rt_runtime_us = {}), or, on cgroup v2, which has no such file, start flightstack in the \
         root cgroup or on a kernel without real-time group scheduling (rt_group_sched=0)",
        shown(limit),
        cgroup(),
        std::fs::read_to_string("/proc/sys/kernel/sched_rt_runtime_us")
            .map_or("unknown".into(), |v| v.trim().to_owned())
    )
}

/// Refuses to lock memory under a finite RLIMIT_MEMLOCK without
/// CAP_IPC_LOCK: MCL_FUTURE would then fail every allocation past the limit,
/// mid-flight, so it is not tried.
pub(super) fn memory_lock_allowed() -> Result<(), String> {
    match soft_limit(libc::RLIMIT_MEMLOCK) {
        Some(limit) if !has_capability(CAP_IPC_LOCK) => Err(format!(
            "memory not locked: RLIMIT_MEMLOCK is {} KiB (`ulimit -l`) and locking future memory would make every \
             allocation past it fail, so mlockall is not tried. {}",
            limit / 1024,
            MEMLOCK_CONFIGURE
        )),
        _ => Ok(()),
    }
}

/// Why mlockall failed with `error` (ENOMEM, EPERM).
pub(super) fn memory_lock_refused(error: &std::io::Error) -> String {
    format!(
        "mlockall refused ({error}) with RLIMIT_MEMLOCK {} (`ulimit -l`). {MEMLOCK_CONFIGURE}",
        soft_limit(libc::RLIMIT_MEMLOCK).map_or("unlimited".into(), |limit| format!("{} KiB", limit / 1024))
    )
}

const MEMLOCK_CONFIGURE: &str = "Allow it with `@realtime - memlock unlimited` in /etc/security/limits.conf \
     (then log in again; LimitMEMLOCK=infinity in a systemd unit), or `sudo setcap cap_ipc_lock+ep` on the binary";

/// Why the affinity to `cpus` was refused: the CPUs this process may run on
/// are `allowed`.
pub(super) fn not_cpus_here(cpus: &[usize], allowed: &[usize]) -> String {
    format!(
        "CPU affinity {cpus:?} refused: this process may run on CPUs {allowed:?} only (sched_getaffinity); name \
         those in `cpus`"
    )
}

/// The soft limit of `resource`; `None`: unlimited (or unknown).
fn soft_limit(resource: Resource) -> Option<u64> {
    let mut limit = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
    // SAFETY: getrlimit writes one rlimit into `limit`, which outlives the call.
    let known = unsafe { libc::getrlimit(resource, &mut limit) } == 0;
    (known && limit.rlim_cur != libc::RLIM_INFINITY).then_some(limit.rlim_cur)
}

fn shown(limit: Option<u64>) -> String {
    limit.map_or("unlimited".into(), |limit| limit.to_string())
}

/// Whether this process has capability `bit` in effect (`CapEff`).
fn has_capability(bit: u32) -> bool {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|line| line.strip_prefix("CapEff:"))
        .and_then(|mask| u64::from_str_radix(mask.trim(), 16).ok())
        .is_some_and(|mask| mask & (1 << bit) != 0)
}

/// This process's cgroup of the cpu controller (cgroup v1) or of the unified
/// hierarchy (v2), from `/proc/self/cgroup`.
fn cgroup() -> String {
    let text = std::fs::read_to_string("/proc/self/cgroup").unwrap_or_default();
    text.lines()
        .find_map(|line| {
            let mut fields = line.splitn(3, ':');
            let (_, controllers, path) = (fields.next()?, fields.next()?, fields.next()?);
            (controllers.is_empty() || controllers.split(',').any(|c| c == "cpu")).then(|| path.to_owned())
        })
        .unwrap_or_else(|| "(unknown)".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hints_say_what_to_configure() {
        let fifo = fifo_not_permitted(80);
        assert!(fifo.contains("priority 80") && fifo.contains("RLIMIT_RTPRIO"), "{fifo}");
        let memory = memory_lock_refused(&std::io::Error::from_raw_os_error(libc::ENOMEM));
        assert!(memory.contains("ulimit -l") && memory.contains("memlock unlimited"), "{memory}");
        let cpus = not_cpus_here(&[7], &[0, 1]);
        assert!(cpus.contains("[7]") && cpus.contains("[0, 1]"), "{cpus}");
        assert!(cgroup().starts_with('/') || cgroup() == "(unknown)");
    }
}
