//! Separation from the neighbours of a fleet: whether one is closer than the
//! minimum separation, whether one of those is below (then descending would
//! close on it), how low the vehicle may descend over the neighbours under
//! it, and where beside them it may land instead.

use crate::geofence::Geofence;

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

/// How much farther than the separation a sidestep goes, m, and how far
/// inside the fence it stays: the lateral tracking error (millimetres in a
/// hover, a few centimetres in a step) must not carry the landing back into
/// the barred column or out of the box.
pub const SIDESTEP_MARGIN_M: f64 = 0.05;

/// Bearings a sidestep is searched on, evenly spaced from world +x.
const SIDESTEP_BEARINGS: usize = 16;

/// Radial step of the sidestep search, m.
const SIDESTEP_STEP_M: f64 = 0.01;

/// Whether a vehicle may land at `spot` (world x and y, m): at least
/// `min_m` plus [`SIDESTEP_MARGIN_M`] horizontally from every neighbour
/// (m, world ENU), so the column over it is clear of all of them, and
/// inside `fence` by the margin when one is given.
pub fn landing_spot_clear(spot: [f64; 2], neighbours: &[[f64; 3]], min_m: f64, fence: Option<&Geofence>) -> bool {
    let clear_by = min_m + SIDESTEP_MARGIN_M;
    let column_clear =
        neighbours.iter().all(|p| (p[0] - spot[0]).powi(2) + (p[1] - spot[1]).powi(2) >= clear_by * clear_by);
    let inside = fence.is_none_or(|f| {
        (0..2).all(|i| spot[i] >= f.min_m[i] + SIDESTEP_MARGIN_M && spot[i] <= f.max_m[i] - SIDESTEP_MARGIN_M)
    });
    column_clear && inside
}

/// Whether the level straight path from `own` to `spot` (at `own`'s height;
/// m, world ENU) keeps clear of every neighbour: at least `min_m` plus
/// [`SIDESTEP_MARGIN_M`] from each, except that one already closer at the
/// start (the one the vehicle waits over) may only never come closer than it
/// is. Distances are to the segment's closest point (the distance to a point
/// along a segment is convex, so it never falls below its start value when
/// the path does not head toward the point at first).
pub fn level_path_clear(own: [f64; 3], spot: [f64; 2], neighbours: &[[f64; 3]], min_m: f64) -> bool {
    let path = [spot[0] - own[0], spot[1] - own[1], 0.0];
    let length2: f64 = path.iter().map(|d| d * d).sum();
    let required = min_m + SIDESTEP_MARGIN_M;
    neighbours.iter().all(|p| {
        let to_p = [p[0] - own[0], p[1] - own[1], p[2] - own[2]];
        let along: f64 = (0..3).map(|i| to_p[i] * path[i]).sum();
        let start2: f64 = to_p.iter().map(|d| d * d).sum();
        if start2 < required * required {
            return along <= 0.0;
        }
        let t = if length2 > 0.0 { (along / length2).clamp(0.0, 1.0) } else { 0.0 };
        (0..3).map(|i| (to_p[i] - t * path[i]).powi(2)).sum::<f64>() >= required * required
    })
}

/// Where a vehicle at `own` (m, world ENU) whose column is barred by a
/// neighbour below can land instead: the nearest point (world x and y, m)
/// that [`landing_spot_clear`] allows and [`level_path_clear`] reaches.
/// Searched on 16 bearings in 1 cm steps out to three times `min_m`; `None`
/// when there is no such point (the vehicle waits where it is) or `min_m`
/// is not a finite length above 0.
pub fn sidestep(own: [f64; 3], neighbours: &[[f64; 3]], min_m: f64, fence: Option<&Geofence>) -> Option<[f64; 2]> {
    if !(min_m.is_finite() && min_m > 0.0) {
        return None;
    }
    let steps = (3.0 * min_m / SIDESTEP_STEP_M).ceil() as usize;
    (1..=steps).find_map(|n| {
        let radius = n as f64 * SIDESTEP_STEP_M;
        (0..SIDESTEP_BEARINGS).find_map(|b| {
            let bearing = std::f64::consts::TAU * b as f64 / SIDESTEP_BEARINGS as f64;
            let spot = [own[0] + radius * bearing.cos(), own[1] + radius * bearing.sin()];
            (landing_spot_clear(spot, neighbours, min_m, fence) && level_path_clear(own, spot, neighbours, min_m))
                .then_some(spot)
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn horizontal(a: [f64; 2], b: [f64; 3]) -> f64 {
        (a[0] - b[0]).hypot(a[1] - b[1])
    }

    #[test]
    fn a_sidestep_clears_the_column_by_the_margin_going_the_shortest_way() {
        // Waiting 0.3 m over a neighbour on the floor, 0.1 m west of it.
        let own = [0.0, 0.0, 0.32];
        let under = [-0.1, 0.0, 0.02];
        let spot = sidestep(own, &[under], 0.3, None).unwrap();
        assert!(horizontal(spot, under) >= 0.35 - 1e-9, "{spot:?}");
        assert!(spot[0] > 0.0 && spot[1].abs() < 1e-9, "away from it, east: {spot:?}");
        assert!((spot[0] - 0.25).abs() < 0.011, "the shortest way, 0.25 m: {spot:?}");
        assert_eq!(descent_floor_m([spot[0], spot[1], own[2]], [under], 0.3), None, "the column there is free");
    }

    #[test]
    fn a_sidestep_stays_inside_the_fence_and_clear_of_the_other_neighbours() {
        let own = [0.9, 0.0, 0.32];
        let under = [0.9, 0.0, 0.02];
        let fence =
            Geofence { min_m: [-1.0, -1.0, -0.1], max_m: [1.0, 1.0, 1.5], hard_margin_m: 0.3, max_speed_m_s: 1.0 };
        // The wall east of it, a neighbour level with it to the north.
        let level = [0.9, 0.5, 0.32];
        let spot = sidestep(own, &[under, level], 0.3, Some(&fence)).unwrap();
        assert!(fence.contains([spot[0], spot[1], 0.0]) && spot[0] <= 0.95 + 1e-9, "{spot:?}");
        for p in [under, level] {
            assert!(horizontal(spot, p) >= 0.35 - 1e-9, "{spot:?} beside {p:?}");
        }
        assert!(spot[1] < 0.0 || spot[0] < 0.9, "not toward the level neighbour: {spot:?}");
        // Boxed in: a fence too small to leave the column.
        let small = Geofence { min_m: [0.7, -0.2, -0.1], max_m: [1.1, 0.2, 1.5], ..fence };
        assert_eq!(sidestep(own, &[under], 0.3, Some(&small)), None);
    }

    #[test]
    fn a_level_path_keeps_the_margin_and_never_closes_on_the_neighbour_it_waits_over() {
        let (own, spot) = ([0.0, 0.0, 0.32], [0.9, 0.0]);
        assert!(!level_path_clear(own, spot, &[[0.45, 0.2, 0.32]], 0.3), "passes 0.2 m from a level neighbour");
        assert!(level_path_clear(own, spot, &[[0.45, 0.4, 0.32]], 0.3), "0.4 m away");
        assert!(level_path_clear(own, spot, &[[0.0, 0.0, 0.02]], 0.3), "leaves the one under it");
        assert!(!level_path_clear(own, spot, &[[0.1, 0.0, 0.02]], 0.3), "would first close on the one it waits over");
        assert!(level_path_clear(own, spot, &[[-0.1, 0.0, 0.02]], 0.3), "moves away from it");
    }

    #[test]
    fn a_sidestep_never_passes_close_over_another_neighbour_below() {
        // Waiting over one on the floor; the only open side is east, where a
        // second one hovers 6 cm lower, or rests on the floor, on the way.
        let own = [0.0, 0.0, 0.32];
        let under = [0.0, 0.0, 0.02];
        let fence =
            Geofence { min_m: [-0.1, -0.1, -0.1], max_m: [2.0, 0.1, 1.5], hard_margin_m: 0.3, max_speed_m_s: 1.0 };
        for other in [[0.5, 0.0, 0.26], [0.5, 0.0, 0.02]] {
            assert_eq!(sidestep(own, &[under, other], 0.3, Some(&fence)), None, "over {other:?}");
        }
        // Far below the path, it may be passed over.
        let high = [0.0, 0.0, 0.9];
        assert!(sidestep(high, &[[0.0, 0.0, 0.4], [0.5, 0.0, 0.02]], 0.3, Some(&fence)).is_some());
        assert_eq!(sidestep(own, &[under], f64::INFINITY, None), None, "no separation to keep");
    }

    #[test]
    fn a_sidestep_never_passes_within_the_separation_of_a_neighbour_at_its_height() {
        // The only open side is east, but a neighbour level with it hovers
        // there, 0.6 m away: any spot clear of both lies within the margin of it.
        let own = [0.0, 0.0, 0.32];
        let under = [0.0, 0.0, 0.02];
        let fence =
            Geofence { min_m: [-0.1, -0.1, -0.1], max_m: [2.0, 0.1, 1.5], hard_margin_m: 0.3, max_speed_m_s: 1.0 };
        assert_eq!(sidestep(own, &[under, [0.6, 0.0, 0.32]], 0.3, Some(&fence)), None);
        assert!(sidestep(own, &[under], 0.3, Some(&fence)).is_some_and(|s| s[0] >= 0.35 - 1e-9));
    }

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
