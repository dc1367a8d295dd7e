//! What the `radio` process does with a connected Crazyflie, without the bus:
//! the setpoint gate (a pure state machine fed by timestamps: stale
//! setpoints in flight hand the vehicle to its onboard high-level
//! commander's `land`, on the floor they stop it), connecting with a timeout
//! around every wait, the log blocks, and turning log data into
//! [`VehicleTelemetry`].

use std::future::Future;
use std::time::Duration;

use crazyflie_lib::subsystems::log::{LogData, LogPeriod};
use crazyflie_lib::{Crazyflie, NoTocCache, Value};
use ipc_types::{AttitudeSetpoint, Pose, SampleHeader, VehicleTelemetry};
use tokio::sync::mpsc;

use attitude_lqr::land_plan::{land_duration_s, AIM_INTO_FLOOR_M};

use crate::convert::{bus_euler_from_stabilizer, rpyt_from_setpoint, Rpyt, ABSOLUTE_YAW_PARAM};

/// A setpoint older than this is never sent, ns.
pub const MAX_SETPOINT_AGE_NS: u64 = 50_000_000;
/// A setpoint computed from a pose older than this is never sent, ns: a
/// backstop well above the controller's own pose timeout (100 ms, after
/// which it flies its blind descent without a pose), so the radio stops the
/// motors only when the controller failed to notice a frozen motion capture.
pub const MAX_POSE_AGE_NS: u64 = 250_000_000;
/// The radio's deadline rate, Hz. A new setpoint, pose or event wakes the
/// radio at once (their event services); the deadlines are the watchdog's
/// beat: setpoint staleness, the downlink, the emergency stop's repeats.
pub const WATCHDOG_RATE_HZ: f64 = 200.0;
/// The high-level commander's `land` aims here, m, world z: 5 cm into the
/// floor of the motion-capture frame (Motive's ground plane), so the plan
/// reaches the floor still descending and the position controller holds the
/// vehicle down against the ground effect until the plan ends and the
/// motors stop. Aimed at the floor itself, the plan's last centimetres lift
/// the vehicle again in ground effect and it drops from 2 cm at the end
/// (0.62 m/s from 0.52 m in lockstep on the ground-effect plant; 0.27 m/s
/// aimed 5 cm in).
pub const LAND_TARGET_Z_M: f32 = -AIM_INTO_FLOOR_M as f32;
/// The high-level commander's parameter that, in firmwares that have it,
/// must be 1 for its `land` to be flown.
pub const HIGH_LEVEL_COMMANDER_PARAM: &str = "commander.enHighLevel";
/// With nothing newer from the controller for this long, the newest (still
/// fresh) setpoint is sent again, ns: two controller periods, so a late
/// controller tick does not add a packet.
pub const REPEAT_AFTER_NS: u64 = 10_000_000;

/// Errors of the radio link.
#[derive(Debug, thiserror::Error)]
pub enum RadioError {
    /// A connect-time wait took too long.
    #[error("{what}: no answer within {timeout:?}")]
    Timeout {
        /// What was waited for.
        what: &'static str,
        /// How long.
        timeout: Duration,
    },
    /// No Crazyradio could be opened.
    #[error(
        "no Crazyradio found ({0}). Check that the dongle is plugged in (`lsusb | grep 1915:7777`) and that the udev \
         rule is installed so no root is needed: `sudo cp deploy/udev/99-crazyflie.rules /etc/udev/rules.d/ && sudo \
         udevadm control --reload-rules && sudo udevadm trigger`, then replug the dongle"
    )]
    NoCrazyradio(String),
    /// crazyflie-lib reported an error.
    #[error("{what}: {source}")]
    Lib {
        /// What was being done.
        what: &'static str,
        /// The lib's error.
        source: crazyflie_lib::Error,
    },
    /// A `udp://` link could not be opened.
    #[error(transparent)]
    Udp(#[from] crate::udp_link::UdpLinkError),
    /// The firmware lacks our attitude app.
    #[error(
        "the Crazyflie's firmware does not carry the flightstack attitude app (no log variable {}): build and flash \
         it as deploy/firmware/app_flightstack_attitude/README.md says; the stock controller would fly these setpoints \
         with other gains",
        crate::arming::ATTITUDE_APP_LOG_VARIABLE
    )]
    MissingAttitudeApp,
    /// Nothing answered on a `udp://` link.
    #[error(
        "{uri}: no Crazyflie answered ({reason}); is the firmware SITL or sim-crazyflie running and listening there?"
    )]
    NoAnswer {
        /// The URI.
        uri: String,
        /// What the connect ran into.
        reason: String,
    },
}

/// Await `future` at most `timeout`, naming `what` in the error.
pub async fn within<T>(
    what: &'static str,
    timeout: Duration,
    future: impl Future<Output = Result<T, crazyflie_lib::Error>>,
) -> Result<T, RadioError> {
    match tokio::time::timeout(timeout, future).await {
        Ok(result) => result.map_err(|source| RadioError::Lib { what, source }),
        Err(_) => Err(RadioError::Timeout { what, timeout }),
    }
}

/// What the gate tells the link to send this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outgoing {
    /// The thrust-unlock zero setpoint, then this one.
    UnlockThen(Rpyt),
    /// This setpoint.
    Setpoint(Rpyt),
    /// Setpoints stopped: a stop setpoint and `notify_setpoint_stop`.
    Stop,
    /// Setpoints stopped in flight: `notify_setpoint_stop` (the onboard
    /// high-level commander may take over), then its `land`.
    Land(LandPlan),
    /// Nothing.
    Nothing,
}

/// The high-level commander's `land` the radio sends when the setpoints stop in flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LandPlan {
    /// Where it lands, m, world z ([`LAND_TARGET_Z_M`]).
    pub target_z_m: f32,
    /// How long it takes, s: the last known height above the target at
    /// [`attitude_lqr::land_plan::DESCENT_SPEED_MPS`] (0.2 m/s), at least
    /// [`attitude_lqr::land_plan::MIN_DURATION_S`] (1 s).
    pub duration_s: f32,
}

impl LandPlan {
    /// A land to [`LAND_TARGET_Z_M`] from `z_m` (m, world z), planned as the
    /// simulated Crazyflies plan a land they start themselves.
    pub fn from_height(z_m: f64) -> Self {
        let height_m = (z_m - f64::from(LAND_TARGET_Z_M)).max(0.0);
        let duration_s = land_duration_s(height_m);
        Self { target_z_m: LAND_TARGET_Z_M, duration_s: duration_s as f32 }
    }
}

/// Whether `setpoint` may still be flown at `now_ns`: computed at most
/// [`MAX_SETPOINT_AGE_NS`] ago, from a pose at most [`MAX_POSE_AGE_NS`] old
/// (a setpoint computed without a pose on purpose, `pose_timestamp_ns` 0, as
/// the controller's blind descent is, is judged by its own age alone).
fn is_fresh(setpoint: &AttitudeSetpoint, now_ns: u64) -> bool {
    let computed_recently = now_ns.saturating_sub(setpoint.header.timestamp_ns) <= MAX_SETPOINT_AGE_NS;
    let pose = setpoint.pose_timestamp_ns;
    computed_recently && (pose == 0 || now_ns.saturating_sub(pose) <= MAX_POSE_AGE_NS)
}

/// Decides at each poll what goes to the Crazyflie, from the newest bus
/// setpoint, the newest pose forwarded and the time: a new setpoint at once,
/// the same one again after [`REPEAT_AFTER_NS`], never one older than
/// [`MAX_SETPOINT_AGE_NS`]. When they go stale, a vehicle that was flying
/// (thrust above 0) and has a pose at most [`MAX_POSE_AGE_NS`] old lands
/// onboard ([`Outgoing::Land`], while the poses keep going to its
/// estimator); otherwise the motors stop ([`Outgoing::Stop`]).
#[derive(Debug, Clone, Default)]
pub struct SetpointGate {
    unlocked: bool,
    streaming: bool,
    emergency: bool,
    /// Timestamp of the bus setpoint last sent, and when it was sent, ns.
    last_sent: Option<(u64, u64)>,
    /// Whether the last setpoint sent had thrust above 0.
    flying: bool,
    /// `flying` and `last_sent` before the last unlock, for [`Self::unlock_only`].
    before_unlock: (bool, Option<(u64, u64)>),
    /// The newest pose forwarded: its capture time, ns, and height, m, world z.
    last_pose: Option<(u64, f64)>,
    /// Why the motors may not unlock on the floor now, if they may not.
    refusal: Option<crate::arming::Refusal>,
}

impl SetpointGate {
    /// The decision at `now_ns` (CLOCK_MONOTONIC) for the newest setpoint received.
    pub fn tick(&mut self, now_ns: u64, newest: Option<&AttitudeSetpoint>) -> Outgoing {
        if self.emergency {
            return Outgoing::Nothing;
        }
        let fresh = newest.filter(|s| is_fresh(s, now_ns));
        match fresh {
            // On the floor a refused arming check keeps the thrust locked; in flight nothing is refused.
            Some(_) if !self.unlocked && !self.flying && self.refusal.is_some() => Outgoing::Nothing,
            Some(setpoint) => {
                self.streaming = true;
                let rpyt = rpyt_from_setpoint(setpoint);
                let stamp = setpoint.header.timestamp_ns;
                let due = self.last_sent.is_none_or(|(sent_stamp, sent_at)| {
                    sent_stamp != stamp || now_ns.saturating_sub(sent_at) >= REPEAT_AFTER_NS
                });
                let first = !std::mem::replace(&mut self.unlocked, true);
                if first {
                    self.before_unlock = (self.flying, self.last_sent);
                }
                if first || due {
                    self.last_sent = Some((stamp, now_ns));
                    self.flying = rpyt.thrust > 0;
                }
                match (first, due) {
                    (true, _) => Outgoing::UnlockThen(rpyt),
                    (false, true) => Outgoing::Setpoint(rpyt),
                    (false, false) => Outgoing::Nothing,
                }
            }
            None if std::mem::take(&mut self.streaming) => {
                // notify_setpoint_stop drops the commander to priority DISABLE, which
                // locks the legacy thrust again (crtp_commander_rpyt.c): unlock on resuming.
                self.unlocked = false;
                let was_flying = std::mem::take(&mut self.flying);
                let pose = self.last_pose.filter(|&(at, _)| now_ns.saturating_sub(at) <= MAX_POSE_AGE_NS);
                match pose {
                    Some((_, z_m)) if was_flying => Outgoing::Land(LandPlan::from_height(z_m)),
                    _ => Outgoing::Stop,
                }
            }
            None => Outgoing::Nothing,
        }
    }

    /// Only the unlock of the last [`Outgoing::UnlockThen`] went out
    /// ([`Sent::UnlockOnly`]): the setpoint after it counts as never sent, so
    /// the vehicle is as flying as it was before, and the next fresh setpoint
    /// goes at once.
    pub fn unlock_only(&mut self) {
        (self.flying, self.last_sent) = self.before_unlock;
    }

    /// A tracked pose went to the Crazyflie as external pose: the height a
    /// land would start from.
    pub fn pose_forwarded(&mut self, pose: &Pose) {
        self.last_pose = Some((pose.header.timestamp_ns, pose.position_m[2]));
    }

    /// The arming checks' verdict now ([`crate::arming::check`]): with a
    /// refusal, a vehicle on the floor gets no setpoint, so its thrust stays locked.
    pub fn set_refusal(&mut self, refusal: Option<crate::arming::Refusal>) {
        self.refusal = refusal;
    }

    /// A new connection: the firmware may have locked the thrust (watchdog,
    /// reboot), so the next setpoint goes after an unlock packet.
    pub fn new_link(&mut self) {
        self.unlocked = false;
        self.streaming = false;
        self.last_sent = None;
    }

    /// After an emergency stop nothing more is sent.
    pub fn emergency_stop(&mut self) {
        self.emergency = true;
        self.streaming = false;
    }

    /// Whether the last setpoint sent lifted (thrust above 0): the vehicle may be in the air.
    pub fn flying(&self) -> bool {
        self.flying
    }

    /// Whether an emergency stop was asked for (it stays so for the process's life).
    pub fn emergency_stopped(&self) -> bool {
        self.emergency
    }
}

/// Connect crazyflie-lib over `link` with a timeout around the whole connect path
/// (protocol version, log and param TOCs, memory count).
pub async fn connect_link(link: crazyflie_link::Connection, timeout: Duration) -> Result<Crazyflie, RadioError> {
    within(
        "connecting (protocol version, log and param tables)",
        timeout,
        Crazyflie::connect_from_link(link, NoTocCache),
    )
    .await
}

/// USB vendor and product id of the Crazyradio (PA and 2.0).
pub const CRAZYRADIO_USB_ID: (&str, &str) = ("1915", "7777");
/// USB vendor and product id of a Crazyflie on USB.
pub const CRAZYFLIE_USB_ID: (&str, &str) = ("0483", "5740");

/// Find a USB device by vendor and product id in sysfs (Linux) and check that
/// its device node can be opened without root. rusb panics (inside
/// crazyradio) when libusb cannot start, so the radio looks first.
pub fn check_usb_device(sysfs: &std::path::Path, (vendor, product): (&str, &str)) -> Result<(), RadioError> {
    let read = |dir: &std::path::Path, file: &str| std::fs::read_to_string(dir.join(file)).map(|s| s.trim().to_owned());
    let entries =
        std::fs::read_dir(sysfs).map_err(|e| RadioError::NoCrazyradio(format!("{}: {e}", sysfs.display())))?;
    let mut found = None;
    for dir in entries.flatten().map(|e| e.path()) {
        if read(&dir, "idVendor").ok().as_deref() == Some(vendor)
            && read(&dir, "idProduct").ok().as_deref() == Some(product)
        {
            found = Some(dir);
            break;
        }
    }
    let Some(dir) = found else {
        return Err(RadioError::NoCrazyradio(format!("no USB device {vendor}:{product}")));
    };
    let number = |file| read(&dir, file).ok().and_then(|s| s.parse::<u32>().ok());
    if let (Some(bus), Some(dev)) = (number("busnum"), number("devnum")) {
        let node = format!("/dev/bus/usb/{bus:03}/{dev:03}");
        if let Err(e) = std::fs::OpenOptions::new().read(true).write(true).open(&node) {
            return Err(RadioError::NoCrazyradio(format!(
                "{vendor}:{product} is at {node} but cannot be opened ({e})"
            )));
        }
    }
    Ok(())
}

/// A `udp://` connection closes after this long without a datagram (crazyflie-link's radio timeout).
pub const UDP_SILENCE_TIMEOUT: Duration = Duration::from_secs(1);

/// The process's one crazyflie-link context. Its connections share each
/// Crazyradio (crazyflie-link multiplexes the Crazyflies of one dongle in
/// one context), so one `radio` process serves every Crazyflie on a dongle;
/// two contexts, or two processes, would each claim the USB device.
fn link_context() -> &'static crazyflie_link::LinkContext {
    static CONTEXT: std::sync::OnceLock<crazyflie_link::LinkContext> = std::sync::OnceLock::new();
    CONTEXT.get_or_init(crazyflie_link::LinkContext::new)
}

/// Open `uri` over a Crazyradio (`radio://`, `usb://`) or UDP (`udp://`) (timeout on the dongle and on the link), then connect.
pub async fn connect_uri(uri: &str, timeout: Duration) -> Result<Crazyflie, RadioError> {
    if uri.starts_with("udp://") {
        let link = crate::udp_link::UdpLink::open(uri, UDP_SILENCE_TIMEOUT).await?;
        return connect_link(crazyflie_link::Connection::new(Box::new(link)), timeout)
            .await
            .map_err(|e| RadioError::NoAnswer { uri: uri.to_owned(), reason: e.to_string() });
    }
    if uri.starts_with("radio://") {
        check_usb_device(std::path::Path::new("/sys/bus/usb/devices"), CRAZYRADIO_USB_ID)?;
    } else if uri.starts_with("usb://") {
        check_usb_device(std::path::Path::new("/sys/bus/usb/devices"), CRAZYFLIE_USB_ID)?;
    }
    let owned = uri.to_owned();
    // Opened in a task of its own: a panic inside crazyradio/rusb becomes an error here.
    let open = tokio::spawn(async move { link_context().open_link(&owned).await });
    let link = match tokio::time::timeout(timeout, open).await {
        Err(_) => return Err(RadioError::Timeout { what: "opening the radio link", timeout }),
        Ok(Err(join)) => return Err(RadioError::NoCrazyradio(format!("the USB stack failed: {join}"))),
        Ok(Ok(Err(e))) => {
            let text = format!("{e}");
            return Err(
                if matches!(e, crazyflie_link::Error::CrazyradioError(_) | crazyflie_link::Error::USBSubsystemError(_))
                {
                    RadioError::NoCrazyradio(text)
                } else {
                    RadioError::Lib { what: "opening the radio link", source: crazyflie_lib::Error::from(e) }
                },
            );
        }
        Ok(Ok(Ok(link))) => link,
    };
    connect_link(link, timeout).await
}

/// What the vehicle reports at connect.
#[derive(Debug, Clone)]
pub struct VehicleInfo {
    /// Firmware version string.
    pub firmware: String,
    /// Battery voltage, V (the first `pm.vbat` sample).
    pub battery_v: Option<f32>,
}

/// Log block A: attitude and gyro (24 bytes).
const BLOCK_ATTITUDE: [&str; 6] =
    ["stabilizer.roll", "stabilizer.pitch", "stabilizer.yaw", "gyro.x", "gyro.y", "gyro.z"];
/// Log block B: motors, battery, supervisor state (22 bytes).
const BLOCK_POWER: [&str; 6] = ["motor.m1", "motor.m2", "motor.m3", "motor.m4", "pm.vbat", "supervisor.info"];

/// A log sample from one of the two blocks.
#[derive(Debug)]
pub struct LogSample {
    /// 0: attitude and gyro, 1: motors, battery, supervisor.
    pub block: usize,
    /// The values.
    pub data: LogData,
}

/// Select absolute-yaw mode, enable the high-level commander (in firmwares
/// where it is a parameter; newer ones always run it), read the firmware
/// version, and start the two log blocks at `period_ms` (10 ms = 100 Hz);
/// their samples go to the returned channel.
pub async fn configure(
    cf: &Crazyflie,
    period_ms: u64,
    timeout: Duration,
) -> Result<(VehicleInfo, mpsc::UnboundedReceiver<LogSample>), RadioError> {
    let firmware = within("reading the firmware version", timeout, cf.platform.firmware_version()).await?;
    if !crate::arming::carries_attitude_app(cf.log.names().iter().map(String::as_str)) {
        return Err(RadioError::MissingAttitudeApp);
    }
    within("setting absolute-yaw mode", timeout, cf.param.set(ABSOLUTE_YAW_PARAM, 1u8)).await?;
    let (estimator, kalman) = crate::arming::ESTIMATOR_PARAM;
    within("selecting the Kalman estimator", timeout, cf.param.set(estimator, kalman)).await?;
    if cf.param.names().iter().any(|name| name == HIGH_LEVEL_COMMANDER_PARAM) {
        within("enabling the high-level commander", timeout, cf.param.set(HIGH_LEVEL_COMMANDER_PARAM, 1u8)).await?;
    }
    let (tx, rx) = mpsc::unbounded_channel();
    for (index, names) in [BLOCK_ATTITUDE, BLOCK_POWER].iter().enumerate() {
        let mut block = within("creating a log block", timeout, cf.log.create_block()).await?;
        for name in names {
            match within("adding a log variable", timeout, block.add_variable(name)).await {
                // A firmware without one of them still flies; the telemetry field stays NaN/0.
                Err(RadioError::Lib { source: crazyflie_lib::Error::VariableNotFound, .. }) => {
                    tracing::warn!("log variable {name} is not in this firmware's table of contents");
                }
                other => other?,
            }
        }
        let period =
            LogPeriod::from_millis(period_ms).map_err(|source| RadioError::Lib { what: "log period", source })?;
        let stream = within("starting a log block", timeout, block.start(period)).await?;
        let tx = tx.clone();
        tokio::spawn(async move {
            while let Ok(data) = stream.next().await {
                if tx.send(LogSample { block: index, data }).is_err() {
                    break;
                }
            }
        });
    }
    Ok((VehicleInfo { firmware, battery_v: None }, rx))
}

fn value(data: &LogData, name: &str) -> f32 {
    data.data.get(name).map_or(f32::NAN, |v: &Value| v.to_f64_lossy() as f32)
}

/// Resets the onboard Kalman filter on the external poses
/// (`kalman.resetEstimation` 1, then 0), where the firmware has it.
pub async fn reset_kalman(cf: &Crazyflie) -> Result<(), crazyflie_lib::Error> {
    if cf.param.names().iter().any(|name| name == crate::arming::KALMAN_RESET_PARAM) {
        cf.param.set(crate::arming::KALMAN_RESET_PARAM, 1u8).await?;
        cf.param.set(crate::arming::KALMAN_RESET_PARAM, 0u8).await?;
    }
    Ok(())
}

/// Folds the two log blocks into vehicle telemetry; a sample is complete when the attitude block arrives.
#[derive(Debug, Clone, Default)]
pub struct TelemetryAssembler {
    latest: VehicleTelemetry,
    sequence: u64,
    has_power: bool,
    /// The newest `supervisor.info` bit field.
    pub supervisor_info: u16,
}

impl TelemetryAssembler {
    /// Take in one log sample; the telemetry to publish when it completes one.
    pub fn push(&mut self, sample: &LogSample, link: LinkHealth) -> Option<VehicleTelemetry> {
        let d = &sample.data;
        if sample.block == 1 {
            self.latest.motor_pwm =
                ["motor.m1", "motor.m2", "motor.m3", "motor.m4"].map(|m| value(d, m).clamp(0.0, 65535.0) as u16);
            let vbat = value(d, "pm.vbat");
            self.latest.battery_v = if vbat.is_finite() { vbat } else { 0.0 };
            self.supervisor_info = value(d, "supervisor.info") as u16;
            self.has_power = true;
            return None;
        }
        let [roll, pitch, yaw] = bus_euler_from_stabilizer(
            value(d, "stabilizer.roll"),
            value(d, "stabilizer.pitch"),
            value(d, "stabilizer.yaw"),
        );
        let rates = ["gyro.x", "gyro.y", "gyro.z"].map(|g| value(d, g).to_radians());
        if !self.has_power || ![roll, pitch, yaw, rates[0], rates[1], rates[2]].iter().all(|v| v.is_finite()) {
            return None;
        }
        self.latest.header = SampleHeader::now(self.sequence);
        self.sequence += 1;
        self.latest.roll_rad = roll;
        self.latest.pitch_rad = pitch;
        self.latest.yaw_rad = yaw;
        self.latest.body_rates_radps = rates;
        self.latest.link_quality = if link.quality.is_finite() { link.quality.clamp(0.0, 1.0) } else { 0.0 };
        self.latest.link_latency_ms = if link.latency_ms.is_finite() { link.latency_ms.max(0.0) } else { 0.0 };
        Some(self.latest)
    }

    /// The newest battery voltage, V, once the power block arrived.
    pub fn battery_v(&self) -> Option<f32> {
        self.has_power.then_some(self.latest.battery_v)
    }

    /// The newest onboard yaw, rad, once a complete sample was assembled.
    pub fn yaw_rad(&self) -> Option<f32> {
        (self.sequence > 0).then_some(self.latest.yaw_rad)
    }
}

/// How the radio link does, as the telemetry reports it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkHealth {
    /// Share of packets acknowledged, 0..=1.
    pub quality: f32,
    /// Round trip of the last link-service echo, ms (0 before the first).
    pub latency_ms: f32,
}

impl Default for LinkHealth {
    fn default() -> Self {
        Self { quality: 1.0, latency_ms: 0.0 }
    }
}

/// What [`send`] handed to the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sent {
    /// Everything the gate decided.
    All,
    /// The thrust unlock, but not the setpoint after it: the unlock's
    /// hand-off took that setpoint past its freshness (tell the gate,
    /// [`SetpointGate::unlock_only`]).
    UnlockOnly,
}

/// Send what the gate decided from `newest`, the setpoint it was given. The
/// setpoint that follows a thrust unlock goes only if `newest` is still fresh
/// once the unlock is handed over ([`MAX_SETPOINT_AGE_NS`], [`MAX_POSE_AGE_NS`]).
pub async fn send(
    cf: &Crazyflie,
    decision: Outgoing,
    newest: Option<&AttitudeSetpoint>,
) -> Result<Sent, crazyflie_lib::Error> {
    let rpyt = |r: Rpyt| cf.commander.setpoint_rpyt(r.roll_deg, r.pitch_deg, r.yaw_deg, r.thrust);
    match decision {
        Outgoing::UnlockThen(r) => {
            rpyt(Rpyt::UNLOCK).await?;
            if !newest.is_some_and(|sp| is_fresh(sp, ipc_types::monotonic_now_ns())) {
                return Ok(Sent::UnlockOnly);
            }
            rpyt(r).await?;
        }
        Outgoing::Setpoint(r) => rpyt(r).await?,
        Outgoing::Stop => stop(cf).await?,
        Outgoing::Land(plan) => {
            cf.commander.notify_setpoint_stop(0).await?;
            cf.high_level_commander.land(plan.target_z_m, None, plan.duration_s, None).await?;
        }
        Outgoing::Nothing => {}
    }
    Ok(Sent::All)
}

/// A stop setpoint, then `notify_setpoint_stop` (no grace period).
pub async fn stop(cf: &Crazyflie) -> Result<(), crazyflie_lib::Error> {
    cf.commander.setpoint_stop().await?;
    cf.commander.notify_setpoint_stop(0).await
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setpoint(t_ns: u64, thrust: f32) -> AttitudeSetpoint {
        AttitudeSetpoint {
            header: SampleHeader { timestamp_ns: t_ns, ..SampleHeader::now(0) },
            pose_timestamp_ns: t_ns,
            compute_ns: 0,
            roll_rad: 0.0,
            pitch_rad: 0.0,
            yaw_rad: 0.0,
            thrust_pwm: thrust,
        }
    }

    #[test]
    fn the_gate_unlocks_first_then_streams_then_stops_once_when_setpoints_age() {
        let mut gate = SetpointGate::default();
        let ms = 1_000_000;
        assert_eq!(gate.tick(0, None), Outgoing::Nothing);
        let sp = setpoint(100 * ms, 40000.0);
        assert!(matches!(gate.tick(101 * ms, Some(&sp)), Outgoing::UnlockThen(r) if r.thrust == 40000));
        assert!(matches!(gate.tick(111 * ms, Some(&sp)), Outgoing::Setpoint(_)), "repeated 10 ms later");
        assert!(matches!(gate.tick(150 * ms, Some(&sp)), Outgoing::Setpoint(_)), "50 ms old is still fresh");
        assert_eq!(gate.tick(150 * ms + 1, Some(&sp)), Outgoing::Stop, "never a setpoint older than 50 ms");
        assert_eq!(gate.tick(160 * ms, Some(&sp)), Outgoing::Nothing);
        let again = setpoint(200 * ms, 30000.0);
        assert!(
            matches!(gate.tick(201 * ms, Some(&again)), Outgoing::UnlockThen(_)),
            "the stop locked the thrust again"
        );
    }

    #[test]
    fn a_refused_arming_check_keeps_the_thrust_locked_on_the_floor_but_never_in_flight() {
        let ms = 1_000_000;
        let refusal = crate::arming::Refusal::BatteryLow { battery_v: 3.5, min_v: 3.7 };
        let mut gate = SetpointGate::default();
        gate.set_refusal(Some(refusal));
        assert_eq!(gate.tick(101 * ms, Some(&setpoint(100 * ms, 40000.0))), Outgoing::Nothing, "locked on the floor");
        gate.set_refusal(None);
        assert!(matches!(gate.tick(106 * ms, Some(&setpoint(105 * ms, 40000.0))), Outgoing::UnlockThen(_)));
        // Flying, a reconnect needs an unlock again: a refusal now must not drop the vehicle.
        gate.new_link();
        gate.set_refusal(Some(refusal));
        assert!(matches!(gate.tick(111 * ms, Some(&setpoint(110 * ms, 40000.0))), Outgoing::UnlockThen(_)));
    }

    fn pose_at(t_ns: u64, z_m: f64) -> Pose {
        Pose::new(SampleHeader::new(t_ns, 0), [0.1, -0.2, z_m], [1.0, 0.0, 0.0, 0.0], 1, true, 0.004)
    }

    /// A gate streaming `thrust` from 0 to 100 ms (a setpoint and a pose at
    /// `z_m` every 5 ms, the last at 100 ms), ticked every millisecond.
    fn streamed(thrust: f32, z_m: f64) -> (SetpointGate, AttitudeSetpoint) {
        let ms = 1_000_000;
        let mut gate = SetpointGate::default();
        let mut last = setpoint(0, thrust);
        for t in 0..=100 {
            if t % 5 == 0 {
                last = setpoint(t * ms, thrust);
                gate.pose_forwarded(&pose_at(t * ms, z_m));
            }
            assert_ne!(gate.tick(t * ms, Some(&last)), Outgoing::Stop, "{t} ms");
        }
        (gate, last)
    }

    #[test]
    fn setpoints_stopping_in_flight_hand_the_vehicle_to_the_onboard_land_from_its_last_height() {
        let ms = 1_000_000;
        let (mut gate, last) = streamed(40000.0, 0.5);
        // Poses go on (the radio keeps forwarding them), setpoints do not.
        gate.pose_forwarded(&pose_at(140 * ms, 0.5));
        assert!(matches!(gate.tick(150 * ms, Some(&last)), Outgoing::Setpoint(_)), "still fresh at 50 ms");
        let land = gate.tick(150 * ms + 1, Some(&last));
        assert_eq!(land, Outgoing::Land(LandPlan { target_z_m: -0.05, duration_s: 2.75 }), "0.55 m at 0.2 m/s");
        for t in 151..1000 {
            assert_eq!(gate.tick(t * ms, Some(&last)), Outgoing::Nothing, "once, then the land flies ({t} ms)");
        }
        let again = setpoint(1000 * ms, 30000.0);
        assert!(
            matches!(gate.tick(1000 * ms, Some(&again)), Outgoing::UnlockThen(r) if r.thrust == 30000),
            "a controller back takes over again, after the thrust unlock"
        );
    }

    #[test]
    fn a_land_from_near_the_floor_takes_at_least_1_s() {
        assert_eq!(LandPlan::from_height(0.03), LandPlan { target_z_m: -0.05, duration_s: 1.0 });
        assert_eq!(LandPlan::from_height(-0.1).duration_s, 1.0, "below the target");
        assert_eq!(LandPlan::from_height(0.95).duration_s, 5.0);
    }

    #[test]
    fn setpoints_stopping_on_the_floor_or_without_a_recent_pose_stop_the_motors() {
        let ms = 1_000_000;
        let (mut idle, last) = streamed(0.0, 0.0);
        assert_eq!(idle.tick(150 * ms + 1, Some(&last)), Outgoing::Stop, "thrust 0: not flying");
        // Flying, but the last pose forwarded is 251 ms old: nothing for the onboard estimator to land on.
        let (mut blind, _) = streamed(40000.0, 0.5);
        let stale_at = 100 * ms + MAX_POSE_AGE_NS + 1;
        let fresh = AttitudeSetpoint { pose_timestamp_ns: 0, ..setpoint(stale_at - 10 * ms, 40000.0) };
        assert!(matches!(blind.tick(stale_at - 10 * ms, Some(&fresh)), Outgoing::Setpoint(_)));
        assert_eq!(blind.tick(stale_at - 10 * ms + MAX_SETPOINT_AGE_NS + 1, Some(&fresh)), Outgoing::Stop);
        // No pose ever.
        let mut gate = SetpointGate::default();
        let sp = setpoint(0, 40000.0);
        gate.tick(0, Some(&sp));
        assert_eq!(gate.tick(MAX_SETPOINT_AGE_NS + 1, Some(&sp)), Outgoing::Stop);
    }

    #[test]
    fn an_emergency_stop_wins_over_the_onboard_land() {
        let ms = 1_000_000;
        let (mut gate, last) = streamed(40000.0, 0.5);
        gate.emergency_stop();
        for t in 101..400 {
            assert_eq!(gate.tick(t * ms, Some(&last)), Outgoing::Nothing, "{t} ms");
        }
    }

    #[test]
    fn a_setpoint_dropped_after_its_unlock_leaves_the_vehicle_as_flying_as_it_was() {
        let ms = 1_000_000;
        // On the floor: only the unlock went; when setpoints age the motors stop, no onboard land.
        let mut floor = SetpointGate::default();
        floor.pose_forwarded(&pose_at(100 * ms, 0.015));
        assert!(matches!(floor.tick(101 * ms, Some(&setpoint(100 * ms, 40000.0))), Outgoing::UnlockThen(_)));
        floor.unlock_only();
        assert!(!floor.flying());
        assert_eq!(floor.tick(151 * ms, Some(&setpoint(100 * ms, 40000.0))), Outgoing::Stop);
        // In the air after a reconnect: still flying, so it lands onboard.
        let (mut air, last) = streamed(40000.0, 0.5);
        air.new_link();
        let next = setpoint(last.header.timestamp_ns + 5 * ms, 40000.0);
        air.pose_forwarded(&pose_at(next.header.timestamp_ns, 0.5));
        assert!(matches!(air.tick(next.header.timestamp_ns + ms, Some(&next)), Outgoing::UnlockThen(_)));
        air.unlock_only();
        assert!(air.flying());
        let stale_at = next.header.timestamp_ns + MAX_SETPOINT_AGE_NS + 1;
        assert!(matches!(air.tick(stale_at, Some(&next)), Outgoing::Land(_)));
    }

    #[test]
    fn a_setpoint_computed_from_an_old_pose_is_stale_one_computed_without_a_pose_is_not() {
        let ms = 1_000_000;
        let mut gate = SetpointGate::default();
        let from_old_pose =
            AttitudeSetpoint { pose_timestamp_ns: 1000 * ms - 251 * ms, ..setpoint(1000 * ms, 40000.0) };
        assert_eq!(gate.tick(1000 * ms, Some(&from_old_pose)), Outgoing::Nothing, "a pose 251 ms old");
        let from_recent_pose = AttitudeSetpoint { pose_timestamp_ns: 1000 * ms - 250 * ms, ..from_old_pose };
        assert!(matches!(gate.tick(1000 * ms, Some(&from_recent_pose)), Outgoing::UnlockThen(_)));
        let blind = AttitudeSetpoint { pose_timestamp_ns: 0, ..setpoint(1010 * ms, 30000.0) };
        assert!(matches!(gate.tick(1010 * ms, Some(&blind)), Outgoing::Setpoint(r) if r.thrust == 30000));
    }

    #[test]
    fn a_new_setpoint_goes_at_once_and_an_unchanged_one_is_repeated_after_10_ms() {
        let mut gate = SetpointGate::default();
        let ms = 1_000_000;
        let first = setpoint(10 * ms, 40000.0);
        assert!(matches!(gate.tick(10 * ms, Some(&first)), Outgoing::UnlockThen(_)));
        // Polled at 1 kHz: a late controller tick (7 ms) adds no packet.
        for t in 11..17 {
            assert_eq!(gate.tick(t * ms, Some(&first)), Outgoing::Nothing, "{t} ms");
        }
        let late = setpoint(17 * ms, 41000.0);
        assert!(matches!(gate.tick(17 * ms, Some(&late)), Outgoing::Setpoint(r) if r.thrust == 41000));
        for t in 18..27 {
            assert_eq!(gate.tick(t * ms, Some(&late)), Outgoing::Nothing, "{t} ms");
        }
        // Nothing newer for 10 ms (a dead controller): sent again while fresh.
        assert!(matches!(gate.tick(27 * ms, Some(&late)), Outgoing::Setpoint(_)), "repeated after 10 ms");
    }

    #[test]
    fn after_an_emergency_stop_nothing_is_sent() {
        let mut gate = SetpointGate::default();
        let sp = setpoint(0, 40000.0);
        gate.tick(1, Some(&sp));
        gate.emergency_stop();
        assert_eq!(gate.tick(2, Some(&sp)), Outgoing::Nothing);
        gate.new_link();
        assert_eq!(gate.tick(3, Some(&sp)), Outgoing::Nothing, "not on a new link either");
        assert!(gate.emergency_stopped());
    }

    #[test]
    fn a_missing_crazyradio_is_named_with_the_udev_hint() {
        let dir = std::env::temp_dir().join(format!("radio-sysfs-{}", std::process::id()));
        let other = dir.join("1-1");
        std::fs::create_dir_all(&other).unwrap();
        std::fs::write(other.join("idVendor"), "046d\n").unwrap();
        std::fs::write(other.join("idProduct"), "c077\n").unwrap();
        let err = check_usb_device(&dir, CRAZYRADIO_USB_ID).unwrap_err().to_string();
        assert!(err.contains("no Crazyradio found") && err.contains("99-crazyflie.rules"), "{err}");
        let radio = dir.join("1-2");
        std::fs::create_dir_all(&radio).unwrap();
        std::fs::write(radio.join("idVendor"), "1915\n").unwrap();
        std::fs::write(radio.join("idProduct"), "7777\n").unwrap();
        assert!(check_usb_device(&dir, CRAZYRADIO_USB_ID).is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
