//! The supervisor's state machine.
//!
//! Each tick every condition that holds raises its action; the strongest
//! wins (the order of [`Action`]). The current action stays until a stronger
//! one is raised or its own clear condition holds:
//!
//! | action | raised by | cleared by |
//! |---|---|---|
//! | hold | position command older than `command_hold_after_s`, or pointing outside the geofence; a neighbour below closer than the separation | a fresh command (inside the fence): back to the mission; the neighbour clear: land |
//! | land | command older than `command_land_after_s`, a critical heartbeat silent, link lost, battery low, soft fence, a neighbour beside or above closer than the separation, operator land, a command for the ground (idle, on the ground) while flying above the touchdown height | never (the vehicle stays down) |
//! | blind descent | no usable pose for `pose_timeout_s`; the law's output not finite | usable poses for `pose_recovery_s`: land (never after a law failure) |
//! | motors off | hard fence, or the blind descent's planned duration ran out | never |
//! | emergency stop | the operator | never |
//!
//! Conditions about the flight (poses, commands, heartbeats, link, battery,
//! fence, neighbours) are raised only while airborne; operator requests always.
//! A vehicle too close to a neighbour never descends onto it: with the
//! neighbour below it holds where it is, and lands only once the neighbour
//! is clear; the one below (or beside) lands, away from the other.

use crate::blind_descent::BlindDescent;
use crate::geofence::FenceState;
use crate::limits::FailsafeLimits;
use crate::separation::SeparationState;
use crate::{Action, Reason};

/// An operator's request, from the events stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OperatorRequest {
    /// Land where the vehicle is.
    LandNow,
    /// Motors off at once, for good.
    EmergencyStop,
}

/// What the supervisor looks at in one tick. Ages in ns, measured by the
/// caller at `now_ns` on the clock of the samples' timestamps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inputs {
    /// Now, ns (CLOCK_MONOTONIC in the processes, simulated ns in lockstep).
    pub now_ns: u64,
    /// Whether the vehicle flies (the controller is not holding it on the ground).
    pub airborne: bool,
    /// Last known height above the floor, m (plans the blind descent).
    pub height_m: f64,
    /// Last known vertical speed, m/s, up (plans the blind descent).
    pub vertical_speed_m_s: f64,
    /// Age of the newest usable pose (tracked, finite, not rejected); `None` before the first.
    pub pose_age_ns: Option<u64>,
    /// Age of the newest position command; `None` before the first.
    pub command_age_ns: Option<u64>,
    /// Age of the oldest newest heartbeat among the flight-critical processes
    /// heard so far; `None` when none was heard or none is watched.
    pub heartbeat_age_ns: Option<u64>,
    /// Whether the radio link is lost.
    pub link_lost: bool,
    /// Newest battery voltage, V; `None` when unknown.
    pub battery_v: Option<f64>,
    /// The geofence at the newest pose.
    pub fence: FenceState,
    /// An operator request that arrived since the last tick.
    pub operator: Option<OperatorRequest>,
    /// Whether a neighbour is closer than the minimum separation, and where.
    pub separation: SeparationState,
    /// Whether the newest position command asks for the ground (idle, or on
    /// the ground) while the vehicle flies above the touchdown height: only
    /// the controller's own measurement may stop the motors.
    pub ground_command_in_flight: bool,
    /// Whether the altitude law has put out a value that is not finite.
    pub law_output_not_finite: bool,
    /// Whether the newest position command points outside the geofence.
    pub command_outside_fence: bool,
}

/// The supervisor's decision after a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// What the vehicle does now.
    pub action: Action,
    /// Why.
    pub reason: Reason,
    /// When the action began, ns; 0 for [`Action::None`].
    pub since_ns: u64,
    /// The descent being flown, while the action is [`Action::BlindDescent`].
    pub blind_descent: Option<BlindDescent>,
}

impl Decision {
    /// Thrust of the blind descent at `now_ns`, as a fraction of the hover
    /// estimate; `None` unless the action is [`Action::BlindDescent`].
    pub fn blind_thrust_fraction(&self, now_ns: u64) -> Option<f64> {
        let descent = self.blind_descent.filter(|_| self.action == Action::BlindDescent)?;
        Some(descent.thrust_fraction(now_ns.saturating_sub(self.since_ns) as f64 * 1e-9))
    }
}

/// The failsafe state machine.
#[derive(Debug, Clone)]
pub struct Supervisor {
    limits: FailsafeLimits,
    decision: Decision,
    pose_usable_since_ns: Option<u64>,
    land_requested: bool,
    stop_requested: bool,
}

/// Seconds to ns.
fn ns(seconds: f64) -> u64 {
    (seconds * 1e9).round() as u64
}

impl Supervisor {
    /// A supervisor with `limits` (checked by the caller with [`FailsafeLimits::check`]).
    pub fn new(limits: FailsafeLimits) -> Self {
        Self {
            limits,
            decision: Decision { action: Action::None, reason: Reason::None, since_ns: 0, blind_descent: None },
            pose_usable_since_ns: None,
            land_requested: false,
            stop_requested: false,
        }
    }

    /// The limits in force.
    pub fn limits(&self) -> &FailsafeLimits {
        &self.limits
    }

    /// The current decision.
    pub fn decision(&self) -> Decision {
        self.decision
    }

    /// One tick: raises, holds or clears the action from `inputs`.
    pub fn update(&mut self, inputs: &Inputs) -> Decision {
        let now = inputs.now_ns;
        let pose_usable = inputs.pose_age_ns.is_some_and(|age| age <= ns(self.limits.pose_timeout_s));
        self.pose_usable_since_ns = if pose_usable { Some(self.pose_usable_since_ns.unwrap_or(now)) } else { None };
        match inputs.operator {
            Some(OperatorRequest::EmergencyStop) => self.stop_requested = true,
            Some(OperatorRequest::LandNow) => self.land_requested = true,
            None => {}
        }

        let (wanted, reason) = self.strongest_condition(inputs, pose_usable);
        let current = self.decision.action;
        if wanted.as_u8() > current.as_u8() {
            self.switch(wanted, reason, inputs);
        } else if let Some((cleared, cleared_reason)) = self.cleared(current, inputs) {
            let (action, reason) =
                if wanted.as_u8() > cleared.as_u8() { (wanted, reason) } else { (cleared, cleared_reason) };
            self.switch(action, reason, inputs);
        }
        self.decision
    }

    /// The strongest action a condition raises now, with its reason.
    fn strongest_condition(&self, inputs: &Inputs, pose_usable: bool) -> (Action, Reason) {
        let l = &self.limits;
        let older = |age: Option<u64>, limit_s: f64| age.is_none_or(|a| a > ns(limit_s));
        let blind_ended = self.decision.blind_descent.is_some_and(|d| {
            self.decision.action == Action::BlindDescent
                && inputs.now_ns.saturating_sub(self.decision.since_ns) >= ns(d.duration_s())
        });
        let flying = inputs.airborne;
        // Strongest first: the first that holds wins.
        let conditions = [
            (self.stop_requested, Action::EmergencyStop, Reason::OperatorEmergencyStop),
            (flying && inputs.fence == FenceState::HardBreach, Action::MotorsOff, Reason::HardFenceBreach),
            (flying && blind_ended, Action::MotorsOff, Reason::BlindDescentTimeout),
            (flying && inputs.law_output_not_finite, Action::BlindDescent, Reason::LawOutputNotFinite),
            (flying && !pose_usable, Action::BlindDescent, Reason::PoseLost),
            (self.land_requested, Action::Land, Reason::OperatorLand),
            (flying && inputs.ground_command_in_flight, Action::Land, Reason::GroundCommandInFlight),
            (flying && inputs.fence == FenceState::SoftBreach, Action::Land, Reason::SoftFenceBreach),
            (flying && inputs.separation == SeparationState::NeighbourNear, Action::Land, Reason::SeparationBreach),
            (
                flying && l.battery_land_v > 0.0 && inputs.battery_v.is_some_and(|v| v < l.battery_land_v),
                Action::Land,
                Reason::BatteryLow,
            ),
            (flying && inputs.link_lost, Action::Land, Reason::LinkLost),
            (
                flying && inputs.heartbeat_age_ns.is_some_and(|a| a > ns(l.heartbeat_timeout_s)),
                Action::Land,
                Reason::HeartbeatLost,
            ),
            (flying && older(inputs.command_age_ns, l.command_land_after_s), Action::Land, Reason::CommandLost),
            (flying && inputs.command_outside_fence, Action::Hold, Reason::CommandOutsideFence),
            (flying && older(inputs.command_age_ns, l.command_hold_after_s), Action::Hold, Reason::CommandStale),
            (flying && inputs.separation == SeparationState::NeighbourBelow, Action::Hold, Reason::SeparationBreach),
        ];
        conditions
            .into_iter()
            .find(|(holds, _, _)| *holds)
            .map_or((Action::None, Reason::None), |(_, action, reason)| (action, reason))
    }

    /// Whether `action`'s clear condition holds, and what follows it.
    fn cleared(&self, action: Action, inputs: &Inputs) -> Option<(Action, Reason)> {
        match action {
            Action::Hold if self.decision.reason == Reason::SeparationBreach => {
                (inputs.separation == SeparationState::Clear).then_some((Action::Land, Reason::SeparationBreach))
            }
            Action::Hold if self.decision.reason == Reason::CommandOutsideFence => (!inputs.command_outside_fence
                && inputs.command_age_ns.is_some_and(|a| a <= ns(self.limits.command_hold_after_s)))
            .then_some((Action::None, Reason::None)),
            Action::Hold => inputs
                .command_age_ns
                .is_some_and(|a| a <= ns(self.limits.command_hold_after_s))
                .then_some((Action::None, Reason::None)),
            // A law that failed once is not flown again.
            Action::BlindDescent if self.decision.reason == Reason::LawOutputNotFinite => None,
            Action::BlindDescent => self
                .pose_usable_since_ns
                .is_some_and(|since| inputs.now_ns.saturating_sub(since) >= ns(self.limits.pose_recovery_s))
                .then_some((Action::Land, Reason::PoseRecovered)),
            Action::None | Action::Land | Action::MotorsOff | Action::EmergencyStop => None,
        }
    }

    fn switch(&mut self, action: Action, reason: Reason, inputs: &Inputs) {
        if action == self.decision.action && reason == self.decision.reason {
            return;
        }
        let blind_descent = (action == Action::BlindDescent)
            .then(|| BlindDescent::plan(self.limits.blind_descent, inputs.height_m, inputs.vertical_speed_m_s));
        let since_ns = if action == Action::None { 0 } else { inputs.now_ns };
        self.decision = Decision { action, reason, since_ns, blind_descent };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn limits() -> FailsafeLimits {
        FailsafeLimits {
            pose_freeze_after_s: 0.03,
            pose_timeout_s: 0.1,
            pose_recovery_s: 0.3,
            command_hold_after_s: 0.15,
            command_land_after_s: 0.75,
            heartbeat_timeout_s: 0.5,
            battery_land_v: 3.1,
            blind_descent: crate::blind_descent::tests::PARAMS,
        }
    }

    /// A healthy hover at 0.5 m at `t_ms`: everything fresh.
    fn healthy(t_ms: u64) -> Inputs {
        Inputs {
            now_ns: t_ms * MS,
            airborne: true,
            height_m: 0.5,
            vertical_speed_m_s: 0.0,
            pose_age_ns: Some(5 * MS),
            command_age_ns: Some(10 * MS),
            heartbeat_age_ns: Some(50 * MS),
            link_lost: false,
            battery_v: Some(3.9),
            fence: FenceState::Inside,
            operator: None,
            separation: SeparationState::Clear,
            ground_command_in_flight: false,
            law_output_not_finite: false,
            command_outside_fence: false,
        }
    }

    /// Runs 1 ms ticks from `from_ms` to `to_ms` (exclusive) with `inputs(t_ms)`;
    /// returns each tick's (t_ms, action, reason).
    fn script(
        supervisor: &mut Supervisor,
        from_ms: u64,
        to_ms: u64,
        inputs: impl Fn(u64) -> Inputs,
    ) -> Vec<(u64, Action, Reason)> {
        (from_ms..to_ms)
            .map(|t| {
                let d = supervisor.update(&inputs(t));
                (t, d.action, d.reason)
            })
            .collect()
    }

    /// The first tick at which the action became `action`.
    fn first(timeline: &[(u64, Action, Reason)], action: Action) -> Option<(u64, Reason)> {
        timeline.iter().find(|(_, a, _)| *a == action).map(|&(t, _, r)| (t, r))
    }

    #[test]
    fn a_healthy_flight_raises_nothing() {
        let mut s = Supervisor::new(limits());
        let timeline = script(&mut s, 0, 5000, healthy);
        assert!(timeline.iter().all(|&(_, a, _)| a == Action::None));
        assert_eq!(s.decision().since_ns, 0);
    }

    #[test]
    fn a_stale_command_holds_and_a_fresh_one_clears_the_hold() {
        let mut s = Supervisor::new(limits());
        // The waypointer stalls from 1000 ms to 1400 ms: its newest command ages.
        let stalled = |t: u64| Inputs {
            command_age_ns: Some(if (1000..1400).contains(&t) { (t - 1000) * MS } else { 10 * MS }),
            ..healthy(t)
        };
        let timeline = script(&mut s, 0, 2000, stalled);
        assert_eq!(first(&timeline, Action::Hold), Some((1151, Reason::CommandStale)), "past 150 ms");
        assert_eq!(timeline[1399].1, Action::Hold);
        assert_eq!(timeline[1400].1, Action::None, "a fresh command clears the hold at once");
        assert_eq!(first(&timeline, Action::Land), None);
    }

    #[test]
    fn a_command_lost_for_good_holds_then_lands_and_the_landing_stays() {
        let mut s = Supervisor::new(limits());
        let dead = |t: u64| Inputs { command_age_ns: Some(t.saturating_sub(1000) * MS + MS), ..healthy(t) };
        let timeline = script(&mut s, 1000, 3000, dead);
        assert_eq!(first(&timeline, Action::Hold), Some((1150, Reason::CommandStale)));
        assert_eq!(first(&timeline, Action::Land), Some((1750, Reason::CommandLost)));
        assert_eq!(s.decision().since_ns, 1750 * MS);
        // The waypointer comes back: the landing goes on.
        let timeline = script(&mut s, 3000, 3500, healthy);
        assert!(timeline.iter().all(|&(_, a, r)| a == Action::Land && r == Reason::CommandLost));
    }

    #[test]
    fn a_lost_pose_starts_a_blind_descent_planned_from_the_last_height_then_motors_off() {
        let mut s = Supervisor::new(limits());
        let frozen = |t: u64| Inputs { pose_age_ns: Some(t.saturating_sub(1000) * MS + 5 * MS), ..healthy(t) };
        let timeline = script(&mut s, 1000, 6000, frozen);
        assert_eq!(first(&timeline, Action::BlindDescent), Some((1096, Reason::PoseLost)), "pose 101 ms old");
        let d = s.decision();
        assert_eq!(d.action, Action::MotorsOff);
        assert_eq!(d.reason, Reason::BlindDescentTimeout);
        // From 0.5 m the plan takes 3.277 s: 0.67 s down briskly (0.2 g to
        // 0.75 m/s and back to 0.2), 1.0 s until a vehicle whose estimate is
        // 1.5 % high is down too, 0.3 s margin, the 1 s ramp and 0.3 s.
        let (off_ms, _) = first(&timeline, Action::MotorsOff).unwrap();
        assert_eq!(off_ms, 1096 + 3277);
        let mut s = Supervisor::new(limits());
        script(&mut s, 1000, 1100, frozen);
        let fraction = s.decision().blind_thrust_fraction(1100 * MS).unwrap();
        assert!((fraction - 0.8).abs() < 1e-12, "{fraction}");
    }

    #[test]
    fn poses_back_during_a_blind_descent_end_it_in_a_landing_never_in_the_mission() {
        let mut s = Supervisor::new(limits());
        // Frozen from 1000 to 2000 ms, then fresh poses.
        let gap = |t: u64| Inputs {
            pose_age_ns: Some(if (1000..2000).contains(&t) { (t - 1000) * MS + 5 * MS } else { 5 * MS }),
            ..healthy(t)
        };
        let timeline = script(&mut s, 0, 3000, gap);
        assert_eq!(first(&timeline, Action::BlindDescent), Some((1096, Reason::PoseLost)));
        assert_eq!(timeline[2299].1, Action::BlindDescent, "not before 300 ms of usable poses");
        assert_eq!(first(&timeline, Action::Land), Some((2300, Reason::PoseRecovered)));
        assert_eq!(timeline[2999].1, Action::Land);
        assert_eq!(s.decision().blind_thrust_fraction(3000 * MS), None);
    }

    #[test]
    fn stronger_actions_override_weaker_ones_and_the_emergency_stop_everything() {
        let mut s = Supervisor::new(limits());
        // Holding for a stale command, then the pose is lost too: blind descent.
        let both = |t: u64| Inputs {
            command_age_ns: Some(t * MS),
            pose_age_ns: Some(if t >= 500 { (t - 500) * MS } else { 5 * MS }),
            ..healthy(t)
        };
        let timeline = script(&mut s, 0, 700, both);
        assert_eq!(first(&timeline, Action::Hold).unwrap().0, 151);
        assert_eq!(first(&timeline, Action::BlindDescent).unwrap().0, 601);
        assert_eq!(first(&timeline, Action::Land), None, "a landing needs a position: blind descent wins");
        // The hard fence stops the motors, the soft one lands.
        let mut fenced = Supervisor::new(limits());
        let hard = fenced.update(&Inputs { fence: FenceState::HardBreach, ..healthy(1) });
        assert_eq!((hard.action, hard.reason), (Action::MotorsOff, Reason::HardFenceBreach));
        let mut soft = Supervisor::new(limits());
        let d = soft.update(&Inputs { fence: FenceState::SoftBreach, ..healthy(1) });
        assert_eq!((d.action, d.reason), (Action::Land, Reason::SoftFenceBreach));
        // The operator's stop beats the motors-off, and stays through anything.
        let d = fenced.update(&Inputs { operator: Some(OperatorRequest::EmergencyStop), ..healthy(2) });
        assert_eq!((d.action, d.reason, d.since_ns), (Action::EmergencyStop, Reason::OperatorEmergencyStop, 2 * MS));
        let timeline = script(&mut fenced, 3, 1000, |t| Inputs { airborne: false, ..healthy(t) });
        assert!(timeline.iter().all(|&(_, a, _)| a == Action::EmergencyStop));
    }

    #[test]
    fn battery_heartbeat_link_and_operator_land_each_land() {
        let cases = [
            (Inputs { battery_v: Some(3.0), ..healthy(1) }, Reason::BatteryLow),
            (Inputs { heartbeat_age_ns: Some(501 * MS), ..healthy(1) }, Reason::HeartbeatLost),
            (Inputs { link_lost: true, ..healthy(1) }, Reason::LinkLost),
            (Inputs { operator: Some(OperatorRequest::LandNow), ..healthy(1) }, Reason::OperatorLand),
            (Inputs { ground_command_in_flight: true, ..healthy(1) }, Reason::GroundCommandInFlight),
        ];
        for (inputs, reason) in cases {
            let mut s = Supervisor::new(limits());
            let d = s.update(&inputs);
            assert_eq!((d.action, d.reason), (Action::Land, reason), "{inputs:?}");
        }
        let no_check = FailsafeLimits { battery_land_v: 0.0, ..limits() };
        let d = Supervisor::new(no_check).update(&Inputs { battery_v: Some(2.0), ..healthy(1) });
        assert_eq!(d.action, Action::None, "battery_land_v = 0 turns the check off");
    }

    #[test]
    fn on_the_ground_only_the_operator_raises_anything() {
        let mut s = Supervisor::new(limits());
        let grounded_and_blind = |t: u64| Inputs {
            airborne: false,
            pose_age_ns: None,
            command_age_ns: None,
            battery_v: Some(2.0),
            fence: FenceState::HardBreach,
            link_lost: true,
            ..healthy(t)
        };
        let timeline = script(&mut s, 0, 1000, grounded_and_blind);
        assert!(timeline.iter().all(|&(_, a, _)| a == Action::None));
        let d = s.update(&Inputs { operator: Some(OperatorRequest::LandNow), ..grounded_and_blind(1000) });
        assert_eq!((d.action, d.reason), (Action::Land, Reason::OperatorLand), "stay down");
    }

    #[test]
    fn limits_out_of_order_name_their_key() {
        assert!(limits().check().is_ok());
        let bad = FailsafeLimits { pose_freeze_after_s: 0.2, ..limits() };
        assert_eq!(bad.check().unwrap_err().key, "pose_freeze_after_s");
        let bad = FailsafeLimits { command_land_after_s: 0.1, ..limits() };
        assert_eq!(bad.check().unwrap_err().key, "command_land_after_s");
        let bad = FailsafeLimits { pose_timeout_s: f64::NAN, ..limits() };
        assert_eq!(bad.check().unwrap_err().key, "pose_timeout_s");
    }

    #[test]
    fn a_neighbour_too_close_below_holds_until_clear_then_lands_and_one_beside_lands() {
        let mut s = Supervisor::new(limits());
        let neighbour = |from: u64, to: u64, state: SeparationState| {
            move |t: u64| Inputs {
                separation: if (from..to).contains(&t) { state } else { SeparationState::Clear },
                ..healthy(t)
            }
        };
        let timeline = script(&mut s, 0, 2000, neighbour(500, 1200, SeparationState::NeighbourBelow));
        assert_eq!(first(&timeline, Action::Hold), Some((500, Reason::SeparationBreach)));
        assert!(timeline[500..1200].iter().all(|&(_, a, _)| a == Action::Hold), "held while the neighbour is below");
        assert_eq!(first(&timeline, Action::Land), Some((1200, Reason::SeparationBreach)), "then it lands");
        assert_eq!(timeline.last().unwrap().1, Action::Land, "and stays landing");

        let mut s = Supervisor::new(limits());
        let timeline = script(&mut s, 0, 1000, neighbour(300, 400, SeparationState::NeighbourNear));
        assert_eq!(first(&timeline, Action::Land), Some((300, Reason::SeparationBreach)));
        assert!(first(&timeline, Action::Hold).is_none());
        assert_eq!(timeline.last().unwrap().1, Action::Land);

        let mut s = Supervisor::new(limits());
        let grounded = |t: u64| Inputs { airborne: false, ..neighbour(0, 1000, SeparationState::NeighbourNear)(t) };
        assert!(script(&mut s, 0, 1000, grounded).iter().all(|&(_, a, _)| a == Action::None), "not on the ground");
    }

    #[test]
    fn a_ground_command_in_flight_lands_and_the_landing_stays_when_the_commands_fly_again() {
        let mut s = Supervisor::new(limits());
        // A second waypointer's idle commands from 1000 ms to 1100 ms, then the mission's again.
        let stray = |t: u64| Inputs { ground_command_in_flight: (1000..1100).contains(&t), ..healthy(t) };
        let timeline = script(&mut s, 0, 2000, stray);
        assert_eq!(first(&timeline, Action::Land), Some((1000, Reason::GroundCommandInFlight)));
        assert!(first(&timeline, Action::MotorsOff).is_none(), "never motors off in the air");
        assert_eq!(timeline.last().unwrap().1, Action::Land, "the landing stays");
        let grounded = |t: u64| Inputs { airborne: false, ground_command_in_flight: true, ..healthy(t) };
        let mut s = Supervisor::new(limits());
        assert!(script(&mut s, 0, 100, grounded).iter().all(|&(_, a, _)| a == Action::None), "not on the ground");
    }

    #[test]
    fn a_law_output_not_finite_starts_a_blind_descent_that_returning_poses_do_not_end() {
        let mut s = Supervisor::new(limits());
        let failed = |t: u64| Inputs { law_output_not_finite: t >= 1000, ..healthy(t) };
        let timeline = script(&mut s, 0, 1500, failed);
        assert_eq!(first(&timeline, Action::BlindDescent), Some((1000, Reason::LawOutputNotFinite)));
        // Poses stay usable throughout: a pose-lost descent would land after 300 ms of them.
        assert!(timeline[1000..].iter().all(|&(_, a, _)| a == Action::BlindDescent), "the law is not flown again");
        let d = s.decision();
        let planned = d.blind_descent.expect("a planned descent").duration_s();
        let timeline = script(&mut s, 1500, 1000 + (planned * 1e3) as u64 + 10, failed);
        assert_eq!(timeline.last().map(|&(_, a, r)| (a, r)), Some((Action::MotorsOff, Reason::BlindDescentTimeout)));
    }

    #[test]
    fn a_command_outside_the_fence_holds_until_one_inside_comes() {
        let mut s = Supervisor::new(limits());
        let outside = |t: u64| Inputs { command_outside_fence: (1000..1500).contains(&t), ..healthy(t) };
        let timeline = script(&mut s, 0, 2000, outside);
        assert_eq!(first(&timeline, Action::Hold), Some((1000, Reason::CommandOutsideFence)));
        assert!(timeline[1000..1500].iter().all(|&(_, a, _)| a == Action::Hold), "never flown");
        assert_eq!(timeline[1500].1, Action::None, "a command inside the fence: the mission again");
        assert!(first(&timeline, Action::Land).is_none());
    }
}
