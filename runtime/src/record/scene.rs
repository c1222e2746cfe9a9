//! The 3-D view of a run in Foxglove's schemas: `/tf` (frame transforms)
//! and `/scene` (obstacles, bodies, sonar rays), written at most at
//! 50 Hz, the static part (obstacles, bodies) once a second so a seek
//! anywhere shows it.
//!
//! Frames. Foxglove's `world` is z-up. A UAV run stays in NED: frame
//! `ned` sits under `world`, rotated 180° about x (x north, y east,
//! z down), and `uav` (the truth pose: position, body-to-NED attitude)
//! and `virtual_point` hang under `ned`; the obstacles are drawn in `ned`.
//! A WMR run is planar with z up: `wmr` (x, y, heading φ about z) and the
//! obstacles are in `world` directly, the sonar rays in `wmr`.

use nalgebra::Vector2;
use teleop_sim::sensor::rangefinder::RangefinderParams;
use teleop_sim::world::{Obstacle, World, WorldDesc};

use serde_json::Value;

use super::foxglove::{self, Entity, IDENTITY, Rgba, transform, yaw};

/// Topic of the frame transforms.
pub const TF_TOPIC: &str = "/tf";
/// Topic of the scene entities.
pub const SCENE_TOPIC: &str = "/scene";
/// Shortest time between two `/tf` messages \[ns\] (50 Hz).
pub const TF_PERIOD_NS: u64 = 20_000_000;
/// Time between two re-sends of the static scene \[ns\].
const STATIC_PERIOD_NS: u64 = 1_000_000_000;
/// `world` → `ned`: 180° about x, `[x, y, z, w]`.
pub const NED_IN_WORLD: [f64; 4] = [1.0, 0.0, 0.0, 0.0];

const OBSTACLE: Rgba = Rgba(0.85, 0.15, 0.1, 0.6);
const INFLUENCE: Rgba = Rgba(1.0, 0.6, 0.1, 0.12);
const VP: Rgba = Rgba(0.1, 0.8, 0.2, 0.9);
const BODY: Rgba = Rgba(0.2, 0.4, 0.9, 0.9);
const RAY: Rgba = Rgba(1.0, 0.9, 0.1, 0.9);

/// A UAV scenario's obstacle: centre (NED), radius `μ` the virtual point
/// never reaches, influence radius `d`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UavObstacle {
    /// Centre, NED \[m\].
    pub center: [f64; 3],
    /// `μ` \[m\].
    pub mu: f64,
    /// `d` \[m\].
    pub d: f64,
}

#[derive(Debug, Clone)]
enum Kind {
    Uav(Vec<UavObstacle>),
    Wmr(Box<World>, RangefinderParams),
}

/// What the view has to say at one instant: a `/tf` message and maybe a
/// `/scene` message (`foxglove.FrameTransforms`, `foxglove.SceneUpdate`).
#[derive(Debug, Clone)]
pub struct Frame {
    /// The `/tf` message.
    pub tf: Value,
    /// The `/scene` message, when there is one.
    pub scene: Option<Value>,
}

/// The 3-D view of one run and its pacing.
#[derive(Debug, Clone)]
pub struct View {
    kind: Kind,
    next_tf: u64,
    next_static: u64,
}

impl View {
    fn new(kind: Kind) -> Self {
        Self {
            kind,
            next_tf: 0,
            next_static: 0,
        }
    }

    /// The view of a UAV run with `obstacles`.
    pub fn uav(obstacles: Vec<UavObstacle>) -> Self {
        Self::new(Kind::Uav(obstacles))
    }

    /// The view of a WMR run in `world` with `sonar`.
    pub fn wmr(world: World, sonar: RangefinderParams) -> Self {
        Self::new(Kind::Wmr(Box::new(world), sonar))
    }

    /// The view a scenario's merged config (TOML) and trace columns call
    /// for: a UAV run if the trace has `x1..x3`, a WMR run if it has
    /// `x`, `y`, `phi`; `None` otherwise (or if the config's world does
    /// not parse).
    pub fn for_scenario(config_toml: &str, columns: &[&str]) -> Option<Self> {
        let has = |c: &[&str]| c.iter().all(|n| columns.contains(n));
        let table: toml::Table = config_toml.parse().unwrap_or_default();
        if has(&["x1", "x2", "x3"]) {
            return Some(Self::uav(uav_obstacles(&table)));
        }
        if has(&["x", "y", "phi"]) {
            let desc: WorldDesc = table
                .get("world")
                .and_then(|w| w.clone().try_into().ok())
                .unwrap_or_default();
            let sonar: RangefinderParams = table
                .get("sonar")
                .and_then(|s| s.clone().try_into().ok())
                .unwrap_or_default();
            return World::new(desc).ok().map(|w| Self::wmr(w, sonar));
        }
        None
    }

    /// 20 ms since the last `/tf` (less a tenth, so rows every 20 ms
    /// that round to 19.99… ms are not halved).
    fn due(&mut self, t_ns: u64) -> bool {
        if t_ns + TF_PERIOD_NS / 10 < self.next_tf {
            return false;
        }
        self.next_tf = t_ns + TF_PERIOD_NS;
        true
    }

    fn static_due(&mut self, t_ns: u64) -> bool {
        if t_ns < self.next_static {
            return false;
        }
        self.next_static = t_ns + STATIC_PERIOD_NS;
        true
    }

    /// A UAV sample at `t_ns`: truth position `x` (NED) and attitude
    /// `q_wxyz` (body to NED), virtual point `p` (NED). Written if 20 ms
    /// passed since the last one and `x` is finite; the virtual point's
    /// transform is left out while `p` is not (a silent slave), so the
    /// 3-D view keeps it where it was last seen.
    pub fn uav_pose(
        &mut self,
        t_ns: u64,
        x: [f64; 3],
        q_wxyz: [f64; 4],
        p: [f64; 3],
    ) -> Option<Frame> {
        if !x.iter().all(|v| v.is_finite()) || !self.due(t_ns) {
            return None;
        }
        let [w, qx, qy, qz] = q_wxyz;
        let n = (w * w + qx * qx + qy * qy + qz * qz).sqrt();
        let q = if n.is_finite() && n > 0.0 {
            [qx / n, qy / n, qz / n, w / n]
        } else {
            IDENTITY
        };
        let mut transforms = vec![
            transform(t_ns, "world", "ned", [0.0; 3], NED_IN_WORLD),
            transform(t_ns, "ned", "uav", x, q),
        ];
        if p.iter().all(|v| v.is_finite()) {
            transforms.push(transform(t_ns, "ned", "virtual_point", p, IDENTITY));
        }
        let tf = serde_json::json!({ "transforms": transforms });
        let mut scene = None;
        if self.static_due(t_ns)
            && let Kind::Uav(obstacles) = &self.kind
        {
            let mut obs = Entity::new(t_ns, "ned", "obstacles", false);
            for o in obstacles {
                obs.sphere(o.center, [2.0 * o.mu; 3], OBSTACLE);
                obs.sphere(o.center, [2.0 * o.d; 3], INFLUENCE);
            }
            let mut vp = Entity::new(t_ns, "virtual_point", "virtual_point", true);
            vp.sphere([0.0; 3], [0.1; 3], VP);
            let mut body = Entity::new(t_ns, "uav", "uav", true);
            body.cube([0.0; 3], IDENTITY, [0.35, 0.35, 0.06], BODY);
            body.arrow([0.0; 3], IDENTITY, 0.4, BODY);
            scene = Some(foxglove::scene_update(vec![obs, vp, body]));
        }
        Some(Frame { tf, scene })
    }

    /// A WMR sample at `t_ns`: pose `(x, y, φ)`. Written if 20 ms passed
    /// since the last one, with the sonar rays ray-cast against the world
    /// (noise-free: the trace has no ranges).
    pub fn wmr_pose(&mut self, t_ns: u64, x: f64, y: f64, phi: f64) -> Option<Frame> {
        if !self.due(t_ns) {
            return None;
        }
        let static_due = self.static_due(t_ns);
        let Kind::Wmr(world, sonar) = &self.kind else {
            return None;
        };
        let tf = serde_json::json!({"transforms": [
            transform(t_ns, "world", "wmr", [x, y, 0.0], yaw(phi)),
        ]});
        let mut rays = Entity::new(t_ns, "wmr", "sonar", true);
        let (s, c) = phi.sin_cos();
        let mut segs = Vec::with_capacity(sonar.mount_angles.len());
        for (a, o) in sonar.mount_angles.iter().zip(&sonar.mount_offsets) {
            let origin = Vector2::new(x + c * o[0] - s * o[1], y + s * o[0] + c * o[1]);
            let dir = Vector2::new((phi + a).cos(), (phi + a).sin());
            let r = world
                .ray_cast(origin, dir, sonar.max_range)
                .unwrap_or(sonar.max_range);
            let z = 0.2;
            segs.push(([o[0], o[1], z], [o[0] + r * a.cos(), o[1] + r * a.sin(), z]));
        }
        rays.segments(&segs, 0.015, RAY);
        let mut entities = vec![rays];
        if static_due {
            let mut obs = Entity::new(t_ns, "world", "obstacles", false);
            for o in &world.desc().obstacles {
                wmr_obstacle(&mut obs, o);
            }
            let mut body = Entity::new(t_ns, "wmr", "wmr", true);
            body.cube([0.0, 0.0, 0.125], IDENTITY, [0.455, 0.381, 0.25], BODY);
            body.arrow([0.0, 0.0, 0.26], IDENTITY, 0.4, BODY);
            entities.push(obs);
            entities.push(body);
        }
        Some(Frame {
            tf,
            scene: Some(foxglove::scene_update(entities)),
        })
    }

    /// A `teleop sim` trace row (`value(column)`) at `t_ns`, for the
    /// columns this view reads (the UAV's attitude is not in the trace:
    /// drawn level).
    pub fn trace_row(&mut self, t_ns: u64, value: impl Fn(&str) -> Option<f64>) -> Option<Frame> {
        let v = |n: &str| value(n).unwrap_or(f64::NAN);
        match self.kind {
            Kind::Uav(_) => {
                let x = [v("x1"), v("x2"), v("x3")];
                let p = match (value("p1"), value("p2"), value("p3")) {
                    (Some(a), Some(b), Some(c)) => [a, b, c],
                    _ => x,
                };
                self.uav_pose(t_ns, x, [1.0, 0.0, 0.0, 0.0], p)
            }
            Kind::Wmr(..) => self.wmr_pose(t_ns, v("x"), v("y"), v("phi")),
        }
    }
}

fn wmr_obstacle(e: &mut Entity, o: &Obstacle) {
    const H: f64 = 0.5;
    match *o {
        Obstacle::Pillar { center, radius } => {
            e.cylinder(
                [center[0], center[1], H / 2.0],
                [2.0 * radius, 2.0 * radius, H],
                OBSTACLE,
            );
        }
        Obstacle::Box {
            center,
            half_extents,
            angle,
        } => e.cube(
            [center[0], center[1], H / 2.0],
            yaw(angle),
            [2.0 * half_extents[0], 2.0 * half_extents[1], H],
            OBSTACLE,
        ),
        Obstacle::Wall { a, b } => {
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            e.cube(
                [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), H / 2.0],
                yaw(dy.atan2(dx)),
                [dx.hypot(dy), 0.03, H],
                OBSTACLE,
            );
        }
    }
}

/// `virtual_point.obstacles` of a UAV scenario's config (entries that do
/// not parse are left out).
fn uav_obstacles(table: &toml::Table) -> Vec<UavObstacle> {
    let Some(list) = table
        .get("virtual_point")
        .and_then(|v| v.get("obstacles"))
        .and_then(|o| o.as_array())
    else {
        return Vec::new();
    };
    let f = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
    list.iter()
        .filter_map(|o| {
            let c = o.get("center")?.as_array()?;
            Some(UavObstacle {
                center: [f(c.first()?)?, f(c.get(1)?)?, f(c.get(2)?)?],
                mu: f(o.get("mu")?)?,
                d: f(o.get("d")?)?,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uav_obstacles_parse_from_the_config() {
        let t: toml::Table =
            "[virtual_point]\nobstacles = [ { center = [0.0, 1.5, -1], mu = 0.3, d = 0.8, k = 0.02 } ]\n"
                .parse()
                .unwrap();
        assert_eq!(
            uav_obstacles(&t),
            [UavObstacle {
                center: [0.0, 1.5, -1.0],
                mu: 0.3,
                d: 0.8
            }]
        );
        assert!(uav_obstacles(&toml::Table::new()).is_empty());
    }
}
