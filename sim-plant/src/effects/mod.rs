//! Physical effects: named, composable parts of a plant or model file.
//!
//! Each effect is a pure library of its own force law; [`crate::forces`]
//! composes them into the forces on the vehicle. The plant simulator and the
//! model lab evaluate the very same code.

mod battery;
mod ceiling;
mod downwash;
mod drag;
mod ground;
mod mass_offset;
mod motor_lag;
mod push;
mod thrust_map;

use std::path::Path;

use serde::Deserialize;

pub use battery::BatterySag;
pub use ceiling::CeilingEffect;
pub use downwash::Downwash;
pub use drag::Drag;
pub use ground::GroundEffect;
pub use mass_offset::MassOffset;
pub use motor_lag::MotorLag;
pub use push::Push;
pub use thrust_map::ThrustMapError;
pub use vehicle::ThrustCurve;

use vehicle::config_error::ConfigError;

/// One physical effect with its parameters, as written in a file's
/// `[[effect]]` table: `id = "..."`, for some effects `form = "..."`, then
/// the parameters.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(tag = "id", rename_all = "kebab-case")]
pub enum Effect {
    /// Thrust rises near the floor, per rotor.
    GroundEffect(GroundEffect),
    /// Thrust rises near a ceiling, per rotor.
    CeilingEffect(CeilingEffect),
    /// Aerodynamic drag against the air-relative velocity.
    Drag(Drag),
    /// Battery voltage falls with charge drawn; thrust falls with voltage.
    BatterySag(BatterySag),
    /// First-order lag between PWM command and motor thrust.
    MotorLag(MotorLag),
    /// A payload's mass and gravity moment.
    MassOffset(MassOffset),
    /// Scale and offset errors of the thrust map.
    ThrustMap(ThrustMapError),
    /// Thrust as a polynomial in PWM and battery voltage, replacing the thrust map's line.
    ThrustCurve(ThrustCurve),
    /// A constant outside force over a window of simulated time (a test
    /// disturbance; the model lab neither fits nor evaluates it).
    Push(Push),
    /// A neighbour above blows its rotor wake down on the vehicle (an
    /// interaction: evaluated with the neighbour's state, by the fleet
    /// simulator and the model lab, never by a lone vehicle's model).
    Downwash(Downwash),
}

impl Effect {
    /// The effect's id in files.
    pub fn id(&self) -> &'static str {
        match self {
            Self::GroundEffect(_) => "ground-effect",
            Self::CeilingEffect(_) => "ceiling-effect",
            Self::Drag(_) => "drag",
            Self::BatterySag(_) => "battery-sag",
            Self::MotorLag(_) => "motor-lag",
            Self::MassOffset(_) => "mass-offset",
            Self::ThrustMap(_) => "thrust-map",
            Self::ThrustCurve(_) => "thrust-curve",
            Self::Push(_) => "push",
            Self::Downwash(_) => "downwash",
        }
    }

    /// The effect's form in files, for effects that have several.
    pub fn form(&self) -> Option<&'static str> {
        match self {
            Self::GroundEffect(g) => Some(g.form()),
            Self::Drag(d) => Some(d.form()),
            _ => None,
        }
    }

    /// One line of physics: why the effect exists.
    pub fn explanation(&self) -> &'static str {
        match self {
            Self::GroundEffect(_) => "a rotor near the floor pushes its wake against it; the cushion of slowed air raises thrust at the same PWM",
            Self::CeilingEffect(_) => "a ceiling close above the rotors starves their inflow; the low pressure between rotor and ceiling pulls the vehicle up",
            Self::Drag(_) => "air moving past the airframe and through the rotors brakes the vehicle",
            Self::BatterySag(_) => "as charge is drawn the battery voltage falls, so the same PWM duty spins the motors slower",
            Self::MotorLag(_) => "motor and propeller inertia make thrust follow a PWM step with a first-order lag",
            Self::MassOffset(_) => "a payload adds weight the thrust must carry and, off centre, a gravity moment",
            Self::ThrustMap(_) => "the real motors' thrust line differs from the vehicle file's k_f and offset",
            Self::ThrustCurve(_) => "a motor's thrust grows with the voltage it sees, PWM duty times battery voltage, and not along a line",
            Self::Push(_) => "an outside force (a hand, a gust, a tether) pushes the vehicle for a while",
            Self::Downwash(_) => "a neighbour flying above blows its rotor wake down on the vehicle; the wake's pressure on the rotors pushes it down",
        }
    }

    /// Checks the parameters' physical ranges; `key` is where the effect
    /// stands in its file (e.g. `effect[1]`).
    pub fn validate(&self, file: &Path, key: &str) -> Result<(), ConfigError> {
        let what = format!("{} ({})", self.id(), self.explanation());
        vehicle::config_error::require_in_range(file, key, self.checks(), what)
    }

    /// The parameters outside the range where the effect makes sense (what
    /// [`Self::validate`] refuses), by their keys.
    pub fn implausible_params(&self) -> Vec<&'static str> {
        self.checks().into_iter().filter(|(_, value, ok)| !ok || !value.is_finite()).map(|(key, _, _)| key).collect()
    }

    /// Each parameter's physical-range check: (key, value, ok).
    fn checks(&self) -> Vec<(&'static str, f64, bool)> {
        match self {
            Self::GroundEffect(e) => e.checks(),
            Self::CeilingEffect(e) => e.checks(),
            Self::Drag(e) => e.checks(),
            Self::BatterySag(e) => e.checks(),
            Self::MotorLag(e) => e.checks(),
            Self::MassOffset(e) => e.checks(),
            Self::ThrustMap(e) => e.checks(),
            Self::ThrustCurve(e) => e.checks(),
            Self::Push(e) => e.checks(),
            Self::Downwash(e) => e.checks(),
        }
    }
}

/// The `[[effect]]` list of a file, validated.
pub fn validate_effects(effects: &[Effect], file: &Path) -> Result<(), ConfigError> {
    effects.iter().enumerate().try_for_each(|(i, e)| e.validate(file, &format!("effect[{i}]")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize)]
    struct File {
        effect: Vec<Effect>,
    }

    #[test]
    fn effects_parse_by_id_and_form_with_thesis_defaults() {
        let text = r#"
            [[effect]]
            id = "ground-effect"
            form = "linear"
            [[effect]]
            id = "drag"
            form = "quadratic"
            coefficients = [0.01, 0.01, 0.02]
            [[effect]]
            id = "motor-lag"
            time_constant_s = 0.03
        "#;
        let file: File = toml::from_str(text).unwrap();
        assert_eq!(file.effect[0], Effect::GroundEffect(GroundEffect::thesis_linear()));
        assert_eq!(file.effect[1].form(), Some("quadratic"));
        assert_eq!(file.effect[2].id(), "motor-lag");
        validate_effects(&file.effect, Path::new("p.toml")).unwrap();
    }

    #[test]
    fn an_out_of_range_parameter_names_file_key_and_effect() {
        let bad = [Effect::MotorLag(MotorLag { time_constant_s: -0.1 })];
        let err = validate_effects(&bad, Path::new("p.toml")).unwrap_err().to_string();
        assert!(
            err.contains("p.toml") && err.contains("effect[0].time_constant_s") && err.contains("motor-lag"),
            "{err}"
        );
    }

    #[test]
    fn an_unknown_effect_or_form_is_refused() {
        let unknown = "[[effect]]\nid = \"magic\"\n";
        assert!(toml::from_str::<File>(unknown).unwrap_err().to_string().contains("magic"));
        let bad_form = "[[effect]]\nid = \"ground-effect\"\nform = \"quintic\"\n";
        assert!(toml::from_str::<File>(bad_form).unwrap_err().to_string().contains("quintic"));
    }
}
