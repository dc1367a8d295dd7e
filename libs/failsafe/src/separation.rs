//! Separation from the neighbours of a fleet: whether one is closer than the
//! minimum separation, whether one of those is below (then descending would
//! close on it), and how low the vehicle may descend over the neighbours
//! under it.

/// A neighbour counts as below only this much lower, m: at about one height
/// millimetres of noise must not decide which vehicle holds.
pub const LEVEL_BAND_M: f64 = 0.05;

/// Where the vehicle stands with its neighbours, from their newest poses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SeparationState {
    /// Every neighbour is at least the minimum separation away (or none is known).
    #[default]
    Clear,
    /// A neighbour closer than the separation is below the vehicle (by more
    /// than [`LEVEL_BAND_M`], or at its height and giving way): it must not
    /// descend (the supervisor holds it).
    NeighbourBelow,
    /// Neighbours closer than the separation, none below: it lands, away from them.
    NeighbourNear,
}

/// Squared horizontal and vertical offsets of `p` from `own`, m² and m (up positive).
fn offsets(own: [f64; 3], p: &[f64; 3]) -> (f64, f64) {
    ((p[0] - own[0]).powi(2) + (p[1] - own[1]).powi(2), p[2] - own[2])
}

impl SeparationState {
    /// The state of a vehicle at `own` (m, world ENU) with `neighbours`, each
    /// its position (m, world ENU) and whether it gives way to this vehicle
    /// at one height (within [`LEVEL_BAND_M`]: one of the two must, or both
    /// would land side by side, or hold there), with the minimum separation
    /// `min_m` (m, between centres).
    pub fn of(own: [f64; 3], neighbours: impl IntoIterator<Item = ([f64; 3], bool)>, min_m: f64) -> Self {
        let close: Vec<([f64; 3], bool)> = neighbours
            .into_iter()
            .filter(|(p, _)| {
                let (horizontal2, dz) = offsets(own, p);
                horizontal2 + dz * dz < min_m * min_m
            })
            .collect();
        let below = |(p, gives_way): &([f64; 3], bool)| {
            let dz = own[2] - p[2];
            dz > LEVEL_BAND_M || (*gives_way && dz.abs() <= LEVEL_BAND_M)
        };
        if close.iter().any(below) {
            Self::NeighbourBelow
        } else if close.is_empty() {
            Self::Clear
        } else {
            Self::NeighbourNear
        }
    }
}

/// The lowest height a vehicle at `own` may descend to (m, world z) over
/// the neighbours under it: `min_m` above the highest neighbour lower than
/// it (by more than [`LEVEL_BAND_M`]) within `min_m` horizontally, the
/// column it would descend through; `None` when the column is free.
pub fn descent_floor_m(own: [f64; 3], neighbours: impl IntoIterator<Item = [f64; 3]>, min_m: f64) -> Option<f64> {
    neighbours
        .into_iter()
        .filter(|p| {
            let (horizontal2, dz) = offsets(own, p);
            horizontal2 < min_m * min_m && -dz > LEVEL_BAND_M
        })
        .map(|p| p[2] + min_m)
        .reduce(f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_close_neighbour_below_holds_one_beside_or_above_lands() {
        let own = [0.0, 0.0, 0.5];
        let of = |neighbours: &[[f64; 3]]| SeparationState::of(own, neighbours.iter().map(|p| (*p, false)), 0.3);
        assert_eq!(of(&[[0.4, 0.0, 0.5], [0.0, 0.0, 0.9]]), SeparationState::Clear);
        assert_eq!(of(&[[0.0, 0.0, 0.3]]), SeparationState::NeighbourBelow);
        assert_eq!(of(&[[0.2, 0.0, 0.5]]), SeparationState::NeighbourNear);
        assert_eq!(of(&[[0.0, 0.1, 0.7]]), SeparationState::NeighbourNear);
        assert_eq!(of(&[[0.0, 0.1, 0.7], [0.1, 0.0, 0.4]]), SeparationState::NeighbourBelow, "never onto one below");
        assert_eq!(of(&[]), SeparationState::Clear);
    }

    #[test]
    fn at_one_height_the_one_given_way_to_holds_and_the_other_lands() {
        let (a, b) = ([0.0, 0.0, 0.5], [0.2, 0.0, 0.49]);
        // b gives way to a: a holds (b counts as below it), b lands.
        assert_eq!(SeparationState::of(a, [(b, true)], 0.3), SeparationState::NeighbourBelow);
        assert_eq!(SeparationState::of(b, [(a, false)], 0.3), SeparationState::NeighbourNear);
        // Clearly lower, a neighbour is below whoever gives way.
        assert_eq!(SeparationState::of(a, [([0.0, 0.1, 0.4], false)], 0.3), SeparationState::NeighbourBelow);
    }

    #[test]
    fn the_descent_stops_min_m_over_the_highest_neighbour_in_the_column_below() {
        let own = [0.0, 0.0, 0.8];
        let under = [[0.1, 0.0, 0.02], [0.0, -0.2, 0.3], [0.5, 0.0, 0.1], [0.0, 0.0, 0.9]];
        let floor = descent_floor_m(own, under, 0.3).unwrap();
        assert!((floor - 0.6).abs() < 1e-12, "0.3 m over the one at 0.3 m: {floor}");
        assert_eq!(descent_floor_m(own, [[0.5, 0.0, 0.1], [0.0, 0.0, 0.78]], 0.3), None, "beside, or level");
    }
}
