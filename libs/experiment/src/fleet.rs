//! Several vehicles flown in lockstep in one airspace: each vehicle's
//! waypointer and supervised controller as one flight has them
//! ([`crate::flight`]), the plants in one [`sim_plant::fleet::Fleet`], so
//! each vehicle flies in the others' downwash (when its plant has the
//! effect) and collisions are reported. Every vehicle rests on the floor at
//! its own start and flies its own mission from there (missions are
//! absolute ENU waypoints; take-offs and landings are over the start).

use anyhow::bail;
use sim_plant::fleet::{touching_distance_m, Collision, Fleet};
use sim_plant::lockstep::Simulation;

use crate::flight::{mission_steps, FlightSetup, FlightTrace, FrameRecord, Pilot};

/// One vehicle of a fleet flight.
#[derive(Debug, Clone)]
pub struct FleetMember<'a> {
    /// Its name (the streams' `<vehicle>/` part), unique in the fleet.
    pub name: String,
    /// Plant, controller, mission and seed.
    pub setup: FlightSetup<'a>,
    /// Where it rests on the floor at the start, m, world ENU x and y.
    pub start_xy_m: [f64; 2],
}

/// A flown fleet.
#[derive(Debug, Clone, PartialEq)]
pub struct FleetTrace {
    /// Each vehicle's trace, in fleet order.
    pub traces: Vec<FlightTrace>,
    /// Every contact between two vehicles (closer than their rotors' reach:
    /// the centres within twice arm plus rotor radius of the larger vehicle).
    pub collisions: Vec<Collision>,
}

/// Flies every member's mission at once until the longest ends (a finished
/// mission holds its last command); `progress` is called with the simulated
/// seconds flown about once per simulated second, `observe` with each
/// vehicle's index and every motion-capture frame of it as it is delivered.
/// With `min_separation_m` (m between centres, a fleet's `separation.min_m`)
/// each controller's failsafe watches the others' frames as the controller
/// processes do (a vehicle at one height with another whose name sorts
/// first gives way). The members must be at least one, with distinct names
/// and one physics rate.
pub fn fly_fleet(
    members: &[FleetMember],
    min_separation_m: Option<f64>,
    mut progress: impl FnMut(f64),
    mut observe: impl FnMut(usize, &FrameRecord),
) -> anyhow::Result<FleetTrace> {
    let Some(first) = members.first() else { bail!("a fleet flight needs at least one vehicle") };
    let physics_hz = first.setup.plant.physics_rate_hz;
    for (i, member) in members.iter().enumerate() {
        if members[..i].iter().any(|m| m.name == member.name) {
            bail!("two vehicles of the fleet are called `{}`", member.name);
        }
        if member.setup.plant.physics_rate_hz != physics_hz {
            bail!(
                "{} simulates at {} Hz and {} at {physics_hz} Hz: one airspace steps every plant together",
                member.name,
                member.setup.plant.physics_rate_hz,
                first.name
            );
        }
    }
    let sims =
        members.iter().map(|m| Simulation::new(m.setup.plant, Pilot::start(m.start_xy_m), m.setup.seed)).collect();
    let mut fleet = Fleet::new(sims, touching_distance_m(members.iter().map(|m| &m.setup.plant.vehicle)));
    let mut pilots: Vec<Pilot> = members
        .iter()
        .map(|m| {
            let pilot = Pilot::new(&m.setup, m.start_xy_m);
            match min_separation_m {
                Some(min_m) if members.len() > 1 => {
                    let gives_way = members.iter().filter(|n| n.name != m.name).map(|n| n.name > m.name).collect();
                    pilot.with_separation(min_m, gives_way)
                }
                _ => pilot,
            }
        })
        .collect();
    let total_steps = members.iter().map(|m| mission_steps(&m.setup)).max().unwrap_or(0);
    let mut collisions = Vec::new();
    for step in 0..total_steps {
        let t = fleet.vehicles()[0].time_s();
        for (pilot, sim) in pilots.iter_mut().zip(fleet.vehicles_mut()) {
            pilot.before_physics(step, sim);
        }
        let stepped = fleet.step();
        collisions.extend(stepped.collisions);
        if min_separation_m.is_some() {
            for (j, frame) in stepped.frames.iter().enumerate() {
                let Some(frame) = frame else { continue };
                for (i, pilot) in pilots.iter_mut().enumerate().filter(|(i, _)| *i != j) {
                    // Vehicle i's neighbours are the others in fleet order.
                    pilot.observe_neighbour(if j < i { j } else { j - 1 }, frame);
                }
            }
        }
        for (i, ((pilot, sim), delivered)) in
            pilots.iter_mut().zip(fleet.vehicles_mut()).zip(stepped.frames).enumerate()
        {
            pilot.after_physics(step, sim, delivered, &mut |record| observe(i, record));
        }
        if step.is_multiple_of(u64::from(physics_hz)) {
            progress(t);
        }
    }
    Ok(FleetTrace { traces: pilots.into_iter().map(Pilot::into_trace).collect(), collisions })
}

#[cfg(test)]
mod tests {
    use super::*;
    use controller::{ControllerChoice, ControllerConfig};
    use ipc_types::FailsafeAction as Action;
    use sim_plant::effects::{Downwash, Effect};
    use sim_plant::plant_file::PlantConfig;
    use waypointer::Mission;

    fn hover(height_m: f64, at: [f64; 2]) -> Mission {
        let text = format!(
            "[[segment]]\nkind = \"idle\"\nduration_s = 0.5\n[[segment]]\nkind = \"takeoff\"\nheight_m = {height_m}\nduration_s = 4.0\n\
             [[segment]]\nkind = \"goto\"\nx_m = {}\ny_m = {}\nheight_m = {height_m}\nduration_s = 12.0\n",
            at[0], at[1]
        );
        Mission::from_toml(&text, "hover.toml").unwrap()
    }

    fn member<'a>(name: &str, plant: &'a PlantConfig, mission: &'a Mission, start: [f64; 2]) -> FleetMember<'a> {
        let setup = FlightSetup {
            plant,
            controller: ControllerConfig::thesis(),
            choice: ControllerChoice::Pid,
            mission,
            seed: 3,
        };
        FleetMember { name: name.into(), setup, start_xy_m: start }
    }

    #[test]
    fn each_vehicle_flies_its_own_mission_from_its_own_start_and_one_under_another_works_harder() {
        let mut plant = PlantConfig::thesis_default();
        plant.effects = vec![Effect::Downwash(Downwash::with_coefficient(0.5))];
        let (low, high, aside) = (hover(0.4, [0.5, 0.0]), hover(0.8, [0.5, 0.0]), hover(0.6, [-0.5, 1.0]));
        let members = [
            member("cf1", &plant, &high, [0.0, 0.0]),
            member("cf2", &plant, &low, [0.5, 0.0]),
            member("cf3", &plant, &aside, [-0.5, 1.0]),
        ];
        let mut frames = [0usize; 3];
        let flown = fly_fleet(&members, None, |_| {}, |i, _| frames[i] += 1).unwrap();
        assert!(flown.collisions.is_empty(), "{:?}", flown.collisions);
        assert!(frames.iter().all(|&n| (n as f64 - 16.5 * plant.mocap.rate_hz).abs() <= 2.0), "{frames:?}");
        let ground = plant.floor_z_m + plant.vehicle.geometry.contact_offset_m;
        let end = |i: usize| flown.traces[i].samples.last().unwrap().clone();
        for (i, goal) in [[0.5, 0.0, 0.8], [0.5, 0.0, 0.4], [-0.5, 1.0, 0.6]].iter().enumerate() {
            let p = end(i).true_position_m;
            assert!((p[0] - goal[0]).abs() < 0.05 && (p[1] - goal[1]).abs() < 0.05, "cf{}: {p:?}", i + 1);
            assert!((p[2] - ground - goal[2]).abs() < 0.02, "cf{}: {p:?}", i + 1);
        }
        // Alone, cf2 hovers at 0.4 m on less thrust than under cf1's wake.
        let alone = fly_fleet(&members[1..2], None, |_| {}, |_, _| {}).unwrap();
        let thrust = |trace: &FlightTrace| trace.samples.last().unwrap().thrust_pwm;
        assert!(
            thrust(&flown.traces[1]) > 1.03 * thrust(&alone.traces[0]),
            "{} {}",
            thrust(&flown.traces[1]),
            thrust(&alone.traces[0])
        );
    }

    /// The failsafe actions `trace` went through, in order.
    fn actions(trace: &FlightTrace) -> Vec<Action> {
        let mut changes: Vec<Action> = Vec::new();
        for s in &trace.samples {
            if changes.last() != Some(&s.failsafe) {
                changes.push(s.failsafe);
            }
        }
        changes
    }

    #[test]
    fn with_a_separation_the_failsafes_watch_the_fleet_as_the_processes_do() {
        // cf2 hovers at 0.75 m, 0.4 m east of cf1 at 0.5 m; from 8 s a 50 mN
        // push drives it west, over cf1 (tests/tests/fleet.rs, in lockstep).
        let plant = PlantConfig::thesis_default();
        let mut pushed = plant.clone();
        let push = sim_plant::effects::Push { force_n: [-0.05, 0.0, 0.0], start_s: 8.0, duration_s: 2.0 };
        pushed.effects.push(Effect::Push(push));
        let (low, high) = (hover(0.5, [0.0, 0.0]), hover(0.75, [0.4, 0.0]));
        let mut members = [member("cf1", &plant, &low, [0.0, 0.0]), member("cf2", &pushed, &high, [0.4, 0.0])];
        for m in &mut members {
            m.setup.choice = ControllerChoice::MracRbf;
        }
        let blind = fly_fleet(&members, None, |_| {}, |_, _| {}).unwrap();
        assert!(blind.traces.iter().all(|t| actions(t) == [Action::None]), "no watch, no action");
        let watched = fly_fleet(&members, Some(0.3), |_| {}, |_, _| {}).unwrap();
        assert!(watched.collisions.is_empty(), "{:?}", watched.collisions);
        assert_eq!(actions(&watched.traces[0]), [Action::None, Action::Land], "cf1, below, lands");
        assert_eq!(actions(&watched.traces[1]), [Action::None, Action::Hold, Action::Land], "cf2 holds, then lands");
        let (cf1, cf2) = (&watched.traces[0].samples, &watched.traces[1].samples);
        let after_the_push = |t_s: f64| t_s > 10.0;
        // The push itself carries cf2 over cf1 0.25 m up; from its end on, never lower.
        let over: Vec<f64> = cf1
            .iter()
            .zip(cf2)
            .filter(|(a, b)| {
                let (t_s, a, b) = (a.t_s, a.true_position_m, b.true_position_m);
                after_the_push(t_s) && (a[0] - b[0]).hypot(a[1] - b[1]) < 0.3
            })
            .map(|(a, b)| b.true_position_m[2] - a.true_position_m[2])
            .collect();
        let lowest_over = over.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(lowest_over > 0.25, "cf2 came down to {lowest_over:.3} m over cf1");
    }

    #[test]
    fn at_one_height_the_vehicle_whose_name_sorts_first_holds_and_the_other_lands() {
        // Three at 0.5 m; from 8 s a 45 mN push drives cf3 west at cf2, 0.5 m
        // away; cf1 hovers 1 m beyond cf2. Every neighbour index and give-way
        // flag shows: cf2 holds (it sorts first of the pair), cf3 lands, cf1
        // does nothing.
        let plant = PlantConfig::thesis_default();
        let mut pushed = plant.clone();
        let push = sim_plant::effects::Push { force_n: [-0.045, 0.0, 0.0], start_s: 8.0, duration_s: 2.0 };
        pushed.effects.push(Effect::Push(push));
        let missions = [hover(0.5, [-1.0, 0.0]), hover(0.5, [0.0, 0.0]), hover(0.5, [0.5, 0.0])];
        let mut members = [
            member("cf1", &plant, &missions[0], [-1.0, 0.0]),
            member("cf2", &plant, &missions[1], [0.0, 0.0]),
            member("cf3", &pushed, &missions[2], [0.5, 0.0]),
        ];
        for m in &mut members {
            m.setup.choice = ControllerChoice::MracRbf;
        }
        let flown = fly_fleet(&members, Some(0.3), |_| {}, |_, _| {}).unwrap();
        assert!(flown.collisions.is_empty(), "{:?}", flown.collisions);
        let changes: Vec<Vec<Action>> = flown.traces.iter().map(actions).collect();
        assert_eq!(
            changes,
            [vec![Action::None], vec![Action::None, Action::Hold, Action::Land], vec![Action::None, Action::Land]]
        );
    }

    #[test]
    fn a_fleet_refuses_two_vehicles_of_one_name_and_plants_at_other_rates() {
        let plant = PlantConfig::thesis_default();
        let mission = hover(0.3, [0.0, 0.0]);
        let twice = [member("cf1", &plant, &mission, [0.0, 0.0]), member("cf1", &plant, &mission, [1.0, 0.0])];
        let err = fly_fleet(&twice, None, |_| {}, |_, _| {}).unwrap_err().to_string();
        assert!(err.contains("two vehicles of the fleet are called `cf1`"), "{err}");
        let faster = PlantConfig { physics_rate_hz: 2000, ..plant.clone() };
        let mixed = [member("cf1", &plant, &mission, [0.0, 0.0]), member("cf2", &faster, &mission, [1.0, 0.0])];
        let err = fly_fleet(&mixed, None, |_| {}, |_, _| {}).unwrap_err().to_string();
        assert!(err.contains("cf2 simulates at 2000 Hz and cf1 at 1000 Hz"), "{err}");
    }
}
