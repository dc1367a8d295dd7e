//! Separation from the neighbours of a fleet: whether one is closer than the
//! minimum separation, and whether one of those is below (then descending
//! would close on it).

/// Where the vehicle stands with its neighbours, from their newest poses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SeparationState {
    /// Every neighbour is at least the minimum separation away (or none is known).
    #[default]
    Clear,
    /// A neighbour closer than the separation is below the vehicle: it must
    /// not descend (the supervisor holds it where it is).
    NeighbourBelow,
    /// Neighbours closer than the separation, none below: it lands, away from them.
    NeighbourNear,
}

impl SeparationState {
    /// The state of a vehicle at `own` (m, world ENU) with neighbours at
    /// `neighbours` (m, world ENU), with the minimum separation `min_m` (m,
    /// between centres).
    pub fn of(own: [f64; 3], neighbours: impl IntoIterator<Item = [f64; 3]>, min_m: f64) -> Self {
        let distance = |p: &[f64; 3]| (0..3).map(|i| (p[i] - own[i]).powi(2)).sum::<f64>().sqrt();
        let close: Vec<[f64; 3]> = neighbours.into_iter().filter(|p| distance(p) < min_m).collect();
        if close.iter().any(|p| p[2] < own[2]) {
            Self::NeighbourBelow
        } else if close.is_empty() {
            Self::Clear
        } else {
            Self::NeighbourNear
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_close_neighbour_below_holds_one_beside_or_above_lands() {
        let own = [0.0, 0.0, 0.5];
        assert_eq!(SeparationState::of(own, [[0.4, 0.0, 0.5], [0.0, 0.0, 0.9]], 0.3), SeparationState::Clear);
        assert_eq!(SeparationState::of(own, [[0.0, 0.0, 0.3]], 0.3), SeparationState::NeighbourBelow);
        assert_eq!(SeparationState::of(own, [[0.2, 0.0, 0.5]], 0.3), SeparationState::NeighbourNear);
        assert_eq!(SeparationState::of(own, [[0.0, 0.1, 0.7]], 0.3), SeparationState::NeighbourNear);
        let both = [[0.0, 0.1, 0.7], [0.1, 0.0, 0.45]];
        assert_eq!(SeparationState::of(own, both, 0.3), SeparationState::NeighbourBelow, "never onto one below");
        assert_eq!(SeparationState::of(own, [], 0.3), SeparationState::Clear);
    }
}
