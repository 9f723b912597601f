//! The flown path of each drone, sampled by the log for `/scene`.

use bevy_ecs::entity::Entity;
use nalgebra::Vector3;
use std::collections::HashMap;

/// Each drone's last positions \[m\], world frame, oldest first, at most a given number.
#[derive(Default)]
pub(crate) struct Trails(HashMap<Entity, Vec<Vector3<f64>>>);

impl Trails {
    /// Appends `p` to the trail of `drone`, dropping the oldest points beyond `max_points`.
    pub fn add(&mut self, drone: Entity, p: Vector3<f64>, max_points: usize) {
        let trail = self.0.entry(drone).or_default();
        trail.push(p);
        if trail.len() > max_points {
            trail.drain(..trail.len() - max_points);
        }
    }

    /// The trail of `drone` (empty if it has none yet).
    pub fn points(&self, drone: Entity) -> &[Vector3<f64>] {
        self.0.get(&drone).map_or(&[], Vec::as_slice)
    }
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn a_trail_keeps_the_newest_points() {
        let mut trails = Trails::default();
        let drone = Entity::from_raw_u32(3).unwrap();
        for i in 0..5 {
            trails.add(drone, Vector3::new(f64::from(i), 0.0, 0.0), 3);
        }
        let xs: Vec<f64> = trails.points(drone).iter().map(|p| p.x).collect();
        assert_eq!(xs, [2.0, 3.0, 4.0]);
        assert!(trails.points(Entity::from_raw_u32(4).unwrap()).is_empty());
    }
}
