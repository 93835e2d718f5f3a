//! The UR5's painting scene in rapier3d: a floor, the painting wall in the Y–Z plane and two more
//! surfaces matching the orientation presets; the arm's links as kinematic capsules following
//! the kinematics; the paint gun casts a ray along the tool axis and leaves paint where it hits;
//! a link touching a surface stops the arm.

use nalgebra::{Matrix3, Matrix4, Vector3};
use rapier3d::prelude::*;

use super::kinematics::{frames, position, rotation, Joints, JOINTS};

/// Link capsule radius, m.
pub const LINK_RADIUS: f32 = 0.04;
/// Paint gun range, m.
pub const GUN_RANGE_M: f32 = 0.3;
/// The painting wall's plane, x = this, m (the arm faces −x at q = 0).
pub const WALL_X: f64 = -0.75;

/// The tool orientation of each preset: the tool's z axis faces its surface.
pub fn preset_rotation(preset: usize) -> Matrix3<f64> {
    // Columns: tool x, y, z in the base frame (right-handed).
    let cols = match preset {
        // Wall in the Y–Z plane at x = WALL_X: tool z → −x (home turned 90° about y).
        0 => [[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]],
        // Floor panel: tool z → −z (the home pose's orientation).
        1 => [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]],
        // Side wall in the X–Z plane at y = −0.6: tool z → −y (home turned −90° about x).
        _ => [[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]],
    };
    Matrix3::from_columns(&cols.map(|c| Vector3::new(c[0], c[1], c[2])))
}

/// The scene.
pub struct Ur5Scene {
    world: PhysicsWorld,
    links: Vec<(RigidBodyHandle, ColliderHandle)>,
    surfaces: Vec<(ColliderHandle, &'static str)>,
    /// Paint points left on surfaces, m, base frame.
    pub paint: Vec<[f64; 3]>,
}

fn v3(p: &Vector3<f64>) -> Vector {
    Vector::new(p.x as f32, p.y as f32, p.z as f32)
}

/// A pose at `mid` whose local y axis points along `dir` (for a capsule_y).
fn segment_pose(mid: Vector, dir: Vector) -> Pose {
    let len = dir.length();
    if len < 1e-6 {
        return Pose::from_translation(mid);
    }
    let rot = Rotation::from_rotation_arc(Vector::Y, dir / len);
    Pose::from_parts(mid, rot)
}

impl Ur5Scene {
    /// Floor (top at z = −0.05), the wall, a floor panel and a side wall; the arm at `q`.
    pub fn new(q: &Joints) -> Ur5Scene {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        world.integration_parameters.dt = 0.01;
        let mut surfaces = Vec::new();
        let mut fixed = |name: &'static str, centre: [f32; 3], half: [f32; 3]| {
            let (_, c) = world.insert(
                RigidBodyBuilder::fixed().translation(Vector::new(centre[0], centre[1], centre[2])),
                ColliderBuilder::cuboid(half[0], half[1], half[2]),
            );
            surfaces.push((c, name));
        };
        fixed("floor", [0.0, 0.0, -0.06], [2.0, 2.0, 0.01]);
        fixed("wall", [WALL_X as f32 - 0.01, 0.0, 0.5], [0.01, 0.8, 0.5]);
        fixed("floor panel", [-0.45, 0.4, 0.04], [0.15, 0.15, 0.01]);
        fixed("side wall", [-0.3, -0.61, 0.5], [0.3, 0.01, 0.5]);
        let mut links = Vec::new();
        for _ in 0..JOINTS {
            let (b, c) = world.insert(
                RigidBodyBuilder::kinematic_position_based(),
                ColliderBuilder::capsule_y(0.01, LINK_RADIUS).sensor(true),
            );
            links.push((b, c));
        }
        let mut scene = Ur5Scene {
            world,
            links,
            surfaces,
            paint: Vec::new(),
        };
        scene.update(q);
        scene
    }

    /// Move the links to `q`; returns the surface a link touches, if any.
    pub fn update(&mut self, q: &Joints) -> Option<&'static str> {
        let f = frames(q);
        let mut prev = Vector3::zeros();
        for (i, (body, collider)) in self.links.iter().enumerate() {
            let p = position(&f[i]);
            let (a, b) = (v3(&prev), v3(&p));
            let half = ((b - a).length() / 2.0).max(1e-3);
            if let Some(c) = self.world.colliders.get_mut(*collider) {
                c.set_shape(SharedShape::capsule_y(half, LINK_RADIUS));
            }
            if let Some(rb) = self.world.bodies.get_mut(*body) {
                rb.set_next_kinematic_position(segment_pose((a + b) / 2.0, b - a));
            }
            prev = p;
        }
        self.world.step();
        // The first link stands on the base: its contact with the floor is the mount.
        for (i, (_, collider)) in self.links.iter().enumerate() {
            let Some(c) = self.world.colliders.get(*collider) else {
                continue;
            };
            let hits: Vec<ColliderHandle> = self
                .world
                .intersect_shape(*c.position(), c.shape(), QueryFilter::only_fixed())
                .map(|(h, _)| h)
                .collect();
            for h in hits {
                let name = self
                    .surfaces
                    .iter()
                    .find(|(s, _)| *s == h)
                    .map(|(_, n)| *n)
                    .unwrap_or("scene");
                if !(i == 0 && name == "floor") {
                    return Some(name);
                }
            }
        }
        None
    }

    /// Spray along the tool's z axis from the flange: the paint point, if a surface is in range.
    pub fn spray(&mut self, flange: &Matrix4<f64>) -> Option<[f64; 3]> {
        let origin = v3(&position(flange));
        let dir = v3(&rotation(flange).column(2).into_owned());
        let ray = Ray::new(origin, dir);
        let (_, toi) = self
            .world
            .cast_ray(&ray, GUN_RANGE_M, true, QueryFilter::only_fixed())?;
        let p = ray.point_at(toi);
        let point = [p.x as f64, p.y as f64, p.z as f64];
        self.paint.push(point);
        Some(point)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::platform::ur5::kinematics::forward;

    #[test]
    fn presets_are_rotations() {
        for p in 0..3 {
            let r = preset_rotation(p);
            assert!((r.determinant() - 1.0).abs() < 1e-12);
            assert!((r * r.transpose() - Matrix3::identity()).norm() < 1e-12);
        }
    }

    #[test]
    fn the_home_pose_touches_nothing_and_a_folded_arm_hits_the_floor() {
        let home = [0.0, -1.2, 1.5, -1.87, -1.57, 0.0];
        let mut s = Ur5Scene::new(&home);
        assert_eq!(s.update(&home), None);
        // Shoulder down past horizontal: the upper arm goes through the floor.
        assert_eq!(s.update(&[0.0, 0.6, 0.0, 0.0, 0.0, 0.0]), Some("floor"));
    }

    #[test]
    fn the_gun_paints_the_wall_along_the_tool_axis() {
        let home = [0.0, -1.2, 1.5, -1.87, -1.57, 0.0];
        let mut s = Ur5Scene::new(&home);
        let mut t = forward(&home);
        // A flange 0.1 m in front of the wall, tool z facing it.
        let r = preset_rotation(0);
        for i in 0..3 {
            for j in 0..3 {
                t[(i, j)] = r[(i, j)];
            }
        }
        t[(0, 3)] = WALL_X + 0.1;
        let hit = s.spray(&t).expect("paint");
        assert!((hit[0] - WALL_X).abs() < 1e-4 && (hit[1] - t[(1, 3)]).abs() < 1e-4);
        // Facing away: nothing.
        t[(0, 2)] = 1.0;
        t[(1, 2)] = 0.0;
        t[(2, 2)] = 0.0;
        assert!(s.spray(&t).is_none());
    }
}
