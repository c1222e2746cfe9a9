//! Foxglove's own 3-D message schemas in their JSON encoding
//! (`foxglove.FrameTransforms`, `foxglove.SceneUpdate`): the JSON Schemas
//! recorded with the channels and builders for the messages, with the
//! field names of Foxglove's schema reference.

use serde_json::{Value, json};

/// Schema name of the `/tf` channel.
pub const FRAME_TRANSFORMS: &str = "foxglove.FrameTransforms";
/// Schema name of the `/scene` channel.
pub const SCENE_UPDATE: &str = "foxglove.SceneUpdate";

/// An RGBA colour, components in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rgba(pub f64, pub f64, pub f64, pub f64);

fn num() -> Value {
    json!({"type": "number"})
}

fn object(title: &str, props: &[(&str, Value)]) -> Value {
    let map: serde_json::Map<String, Value> = props
        .iter()
        .map(|(k, v)| ((*k).to_owned(), v.clone()))
        .collect();
    json!({"title": title, "type": "object", "properties": map})
}

fn array(items: Value) -> Value {
    json!({"type": "array", "items": items})
}

fn time_schema() -> Value {
    json!({
        "type": "object",
        "title": "time",
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
        },
    })
}

fn xyz(title: &str) -> Value {
    object(title, &[("x", num()), ("y", num()), ("z", num())])
}

fn quaternion_schema() -> Value {
    object(
        "foxglove.Quaternion",
        &[("x", num()), ("y", num()), ("z", num()), ("w", num())],
    )
}

fn pose_schema() -> Value {
    object(
        "foxglove.Pose",
        &[
            ("position", xyz("foxglove.Vector3")),
            ("orientation", quaternion_schema()),
        ],
    )
}

fn color_schema() -> Value {
    object(
        "foxglove.Color",
        &[("r", num()), ("g", num()), ("b", num()), ("a", num())],
    )
}

fn frame_transform_schema() -> Value {
    object(
        "foxglove.FrameTransform",
        &[
            ("timestamp", time_schema()),
            ("parent_frame_id", json!({"type": "string"})),
            ("child_frame_id", json!({"type": "string"})),
            ("translation", xyz("foxglove.Vector3")),
            ("rotation", quaternion_schema()),
        ],
    )
}

/// The JSON Schema of `foxglove.FrameTransforms`.
pub fn frame_transforms_schema() -> Value {
    object(
        FRAME_TRANSFORMS,
        &[("transforms", array(frame_transform_schema()))],
    )
}

/// The JSON Schema of `foxglove.SceneUpdate` (the primitives this
/// recorder writes: arrows, cubes, spheres, cylinders, lines; the other
/// lists are always empty).
pub fn scene_update_schema() -> Value {
    let solid = |title: &str| {
        object(
            title,
            &[
                ("pose", pose_schema()),
                ("size", xyz("foxglove.Vector3")),
                ("color", color_schema()),
            ],
        )
    };
    let cylinder = object(
        "foxglove.CylinderPrimitive",
        &[
            ("pose", pose_schema()),
            ("size", xyz("foxglove.Vector3")),
            ("bottom_scale", num()),
            ("top_scale", num()),
            ("color", color_schema()),
        ],
    );
    let arrow = object(
        "foxglove.ArrowPrimitive",
        &[
            ("pose", pose_schema()),
            ("shaft_length", num()),
            ("shaft_diameter", num()),
            ("head_length", num()),
            ("head_diameter", num()),
            ("color", color_schema()),
        ],
    );
    let line = object(
        "foxglove.LinePrimitive",
        &[
            (
                "type",
                json!({"type": "integer", "description": "0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST"}),
            ),
            ("pose", pose_schema()),
            ("thickness", num()),
            ("scale_invariant", json!({"type": "boolean"})),
            ("points", array(xyz("foxglove.Point3"))),
            ("color", color_schema()),
            ("colors", array(color_schema())),
            ("indices", array(json!({"type": "integer", "minimum": 0}))),
        ],
    );
    let any = json!({"type": "object"});
    let entity = object(
        "foxglove.SceneEntity",
        &[
            ("timestamp", time_schema()),
            ("frame_id", json!({"type": "string"})),
            ("id", json!({"type": "string"})),
            ("lifetime", time_schema()),
            ("frame_locked", json!({"type": "boolean"})),
            ("metadata", array(any.clone())),
            ("arrows", array(arrow)),
            ("cubes", array(solid("foxglove.CubePrimitive"))),
            ("spheres", array(solid("foxglove.SpherePrimitive"))),
            ("cylinders", array(cylinder)),
            ("lines", array(line)),
            ("triangles", array(any.clone())),
            ("texts", array(any.clone())),
            ("models", array(any)),
        ],
    );
    object(
        SCENE_UPDATE,
        &[
            ("deletions", array(json!({"type": "object"}))),
            ("entities", array(entity)),
        ],
    )
}

/// A Foxglove `time` of `t_ns` nanoseconds.
pub fn time(t_ns: u64) -> Value {
    json!({"sec": t_ns / 1_000_000_000, "nsec": t_ns % 1_000_000_000})
}

/// A `Vector3` / `Point3`.
pub fn vec3(v: [f64; 3]) -> Value {
    json!({"x": v[0], "y": v[1], "z": v[2]})
}

/// A `Quaternion` from `[x, y, z, w]`.
pub fn quat(q: [f64; 4]) -> Value {
    json!({"x": q[0], "y": q[1], "z": q[2], "w": q[3]})
}

/// The identity rotation `[x, y, z, w]`.
pub const IDENTITY: [f64; 4] = [0.0, 0.0, 0.0, 1.0];

/// A rotation by `angle` about z, `[x, y, z, w]`.
pub fn yaw(angle: f64) -> [f64; 4] {
    let h = 0.5 * angle;
    [0.0, 0.0, h.sin(), h.cos()]
}

/// A `Pose`.
pub fn pose(position: [f64; 3], rotation: [f64; 4]) -> Value {
    json!({"position": vec3(position), "orientation": quat(rotation)})
}

fn color(c: Rgba) -> Value {
    json!({"r": c.0, "g": c.1, "b": c.2, "a": c.3})
}

/// One `FrameTransform`.
pub fn transform(
    t_ns: u64,
    parent: &str,
    child: &str,
    translation: [f64; 3],
    rotation: [f64; 4],
) -> Value {
    json!({
        "timestamp": time(t_ns),
        "parent_frame_id": parent,
        "child_frame_id": child,
        "translation": vec3(translation),
        "rotation": quat(rotation),
    })
}

/// A `SceneEntity` being built.
#[derive(Debug, Clone)]
pub struct Entity {
    value: Value,
}

impl Entity {
    /// An empty entity `id` in `frame` (`frame_locked`: it follows that
    /// frame), shown until replaced.
    pub fn new(t_ns: u64, frame: &str, id: &str, frame_locked: bool) -> Self {
        Self {
            value: json!({
                "timestamp": time(t_ns),
                "frame_id": frame,
                "id": id,
                "lifetime": time(0),
                "frame_locked": frame_locked,
                "metadata": [], "arrows": [], "cubes": [], "spheres": [],
                "cylinders": [], "lines": [], "triangles": [], "texts": [], "models": [],
            }),
        }
    }

    fn push(&mut self, list: &str, v: Value) {
        if let Some(a) = self.value.get_mut(list).and_then(Value::as_array_mut) {
            a.push(v);
        }
    }

    /// A sphere (or ellipsoid) of diameters `size`.
    pub fn sphere(&mut self, center: [f64; 3], size: [f64; 3], c: Rgba) {
        self.push(
            "spheres",
            json!({"pose": pose(center, IDENTITY), "size": vec3(size), "color": color(c)}),
        );
    }

    /// A box of sides `size`, centred at `center`, rotated by `rotation`.
    pub fn cube(&mut self, center: [f64; 3], rotation: [f64; 4], size: [f64; 3], c: Rgba) {
        self.push(
            "cubes",
            json!({"pose": pose(center, rotation), "size": vec3(size), "color": color(c)}),
        );
    }

    /// An upright cylinder (axis z) of diameter and height `size`.
    pub fn cylinder(&mut self, center: [f64; 3], size: [f64; 3], c: Rgba) {
        self.push(
            "cylinders",
            json!({
                "pose": pose(center, IDENTITY), "size": vec3(size),
                "bottom_scale": 1.0, "top_scale": 1.0, "color": color(c),
            }),
        );
    }

    /// An arrow from `origin` along the frame's x axis turned by `rotation`.
    pub fn arrow(&mut self, origin: [f64; 3], rotation: [f64; 4], length: f64, c: Rgba) {
        self.push(
            "arrows",
            json!({
                "pose": pose(origin, rotation),
                "shaft_length": 0.75 * length, "shaft_diameter": 0.02,
                "head_length": 0.25 * length, "head_diameter": 0.05,
                "color": color(c),
            }),
        );
    }

    /// Separate segments `(a, b)` (a `LINE_LIST`), `thickness` in m.
    pub fn segments(&mut self, segs: &[([f64; 3], [f64; 3])], thickness: f64, c: Rgba) {
        let points: Vec<Value> = segs
            .iter()
            .flat_map(|(a, b)| [vec3(*a), vec3(*b)])
            .collect();
        self.push(
            "lines",
            json!({
                "type": 2, "pose": pose([0.0; 3], IDENTITY), "thickness": thickness,
                "scale_invariant": false, "points": points, "color": color(c),
                "colors": [], "indices": [],
            }),
        );
    }

    /// The entity's JSON.
    pub fn into_json(self) -> Value {
        self.value
    }
}

/// A `SceneUpdate` adding or replacing `entities`.
pub fn scene_update(entities: Vec<Entity>) -> Value {
    json!({
        "deletions": [],
        "entities": entities.into_iter().map(Entity::into_json).collect::<Vec<_>>(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_have_their_schemas_fields() {
        let tf = json!({"transforms": [transform(1_500_000_000, "world", "uav", [1.0, 2.0, 3.0], yaw(0.3))]});
        let s = frame_transforms_schema();
        let item = &s["properties"]["transforms"]["items"]["properties"];
        for k in item.as_object().unwrap().keys() {
            assert!(tf["transforms"][0].get(k).is_some(), "{k}");
        }
        assert_eq!(tf["transforms"][0]["timestamp"]["sec"], 1);
        assert_eq!(tf["transforms"][0]["timestamp"]["nsec"], 500_000_000);
        let mut e = Entity::new(0, "world", "o", false);
        e.sphere([0.0; 3], [1.0; 3], Rgba(1.0, 0.0, 0.0, 0.5));
        e.segments(
            &[([0.0; 3], [1.0, 0.0, 0.0])],
            0.01,
            Rgba(0.0, 0.0, 1.0, 1.0),
        );
        let u = scene_update(vec![e]);
        let props = scene_update_schema();
        let ent = &props["properties"]["entities"]["items"]["properties"];
        for k in ent.as_object().unwrap().keys() {
            assert!(u["entities"][0].get(k).is_some(), "{k}");
        }
        assert_eq!(
            u["entities"][0]["lines"][0]["points"]
                .as_array()
                .unwrap()
                .len(),
            2
        );
        let q = yaw(1.0);
        let n: f64 = q.iter().map(|v| v * v).sum();
        assert!((n - 1.0).abs() < 1e-12);
    }
}
