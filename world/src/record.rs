//! Recording a run: the world's stream as MCAP — with the scene in the schemas a
//! Foxglove-compatible viewer shows in 3D (`foxglove.SceneUpdate`,
//! `foxglove.FrameTransforms`, JSON) — and as a CSV for analysis.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Cursor;

use serde_json::json;

use crate::objects::Object;
use crate::robot::{BASE_HALF, BASE_Z, CARRIAGE_X0, JAW_Z0};
use crate::sim::World;

const FRAME_TRANSFORMS_SCHEMA: &str = r#"{"title":"foxglove.FrameTransforms","type":"object","properties":{"transforms":{"type":"array","items":{"type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"parent_frame_id":{"type":"string"},"child_frame_id":{"type":"string"},"translation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}},"rotation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}}}}}}"#;

const SCENE_UPDATE_SCHEMA: &str = r#"{"title":"foxglove.SceneUpdate","type":"object","properties":{"deletions":{"type":"array"},"entities":{"type":"array","items":{"type":"object","properties":{"timestamp":{"type":"object"},"frame_id":{"type":"string"},"id":{"type":"string"},"lifetime":{"type":"object"},"frame_locked":{"type":"boolean"},"metadata":{"type":"array"},"arrows":{"type":"array"},"cubes":{"type":"array","items":{"type":"object","properties":{"pose":{"type":"object"},"size":{"type":"object"},"color":{"type":"object"}}}},"spheres":{"type":"array"},"cylinders":{"type":"array"},"lines":{"type":"array"},"triangles":{"type":"array"},"texts":{"type":"array"},"models":{"type":"array"}}}}}}"#;

const ROBOTS_SCHEMA: &str = r#"{"title":"manyhands.WorldTick","type":"object","description":"Every robot's pose, tool and commands at one tick","properties":{"tick":{"type":"integer"},"t_s":{"type":"number"},"robots":{"type":"array"},"measures":{"type":"object"}}}"#;

fn stamp(t_s: f64) -> serde_json::Value {
    let ns = (t_s * 1e9).round() as u64;
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

fn tf(t_s: f64, child: &str, t: [f32; 3], q: [f32; 4]) -> serde_json::Value {
    json!({
        "timestamp": stamp(t_s), "parent_frame_id": "world", "child_frame_id": child,
        "translation": {"x": t[0], "y": t[1], "z": t[2]},
        "rotation": {"x": q[0], "y": q[1], "z": q[2], "w": q[3]},
    })
}

fn yaw_quat(yaw: f32) -> [f32; 4] {
    [0.0, 0.0, (yaw / 2.0).sin(), (yaw / 2.0).cos()]
}

fn cube_entity(
    frame: &str,
    id: &str,
    size: [f32; 3],
    offset: [f32; 3],
    color: [f32; 4],
) -> serde_json::Value {
    json!({
        "timestamp": stamp(0.0), "frame_id": frame, "id": id, "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": true, "metadata": [], "arrows": [],
        "cubes": [{"pose": {"position": {"x": offset[0], "y": offset[1], "z": offset[2]},
                             "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
                   "size": {"x": size[0], "y": size[1], "z": size[2]},
                   "color": {"r": color[0], "g": color[1], "b": color[2], "a": color[3]}}],
        "spheres": [], "cylinders": [], "lines": [], "triangles": [], "texts": [], "models": [],
    })
}

fn body_frames(objects: &[Object]) -> Vec<(String, [f32; 3])> {
    let mut out = Vec::new();
    for (oi, o) in objects.iter().enumerate() {
        for (bi, half) in o.body_half_m.iter().enumerate() {
            out.push((
                format!("object{oi}/body{bi}"),
                [2.0 * half.x, 2.0 * half.y, 2.0 * half.z],
            ));
        }
    }
    out
}

/// The world's stream as MCAP bytes: `/scene` once, `/tf` and `/world` at 50 Hz.
pub fn mcap_bytes(
    world: &World,
    metadata: BTreeMap<String, String>,
) -> Result<Vec<u8>, mcap::McapError> {
    let mut w = mcap::WriteOptions::new()
        .profile("manyhands-world")
        .library(concat!("manyhands-world ", env!("CARGO_PKG_VERSION")))
        .create(Cursor::new(Vec::new()))?;
    let s_tf = w.add_schema(
        "foxglove.FrameTransforms",
        "jsonschema",
        FRAME_TRANSFORMS_SCHEMA.as_bytes(),
    )?;
    let s_scene = w.add_schema(
        "foxglove.SceneUpdate",
        "jsonschema",
        SCENE_UPDATE_SCHEMA.as_bytes(),
    )?;
    let s_world = w.add_schema(
        "manyhands.WorldTick",
        "jsonschema",
        ROBOTS_SCHEMA.as_bytes(),
    )?;
    let none = BTreeMap::new();
    let c_tf = w.add_channel(s_tf, "/tf", "json", &none)?;
    let c_scene = w.add_channel(s_scene, "/scene", "json", &none)?;
    let c_world = w.add_channel(s_world, "/world", "json", &none)?;

    let mut entities = vec![cube_entity(
        "world",
        "floor",
        [4.0, 4.0, 0.01],
        [0.6, 0.0, -0.005],
        [0.85, 0.85, 0.8, 1.0],
    )];
    if let Some(t) = &world.scene.table {
        let h = t.height_m as f32;
        entities.push(cube_entity(
            "world",
            "table",
            [
                2.0 * t.half_extents_m[0] as f32,
                2.0 * t.half_extents_m[1] as f32,
                0.03,
            ],
            [t.center_m[0] as f32, t.center_m[1] as f32, h - 0.015],
            [0.55, 0.4, 0.25, 1.0],
        ));
    }
    for r in &world.robots {
        let color = if r.vertical_jaws() {
            [0.2, 0.45, 0.9, 1.0]
        } else {
            [0.9, 0.5, 0.15, 1.0]
        };
        entities.push(cube_entity(
            &r.id,
            &format!("{}/base", r.id),
            [2.0 * BASE_HALF.x, 2.0 * BASE_HALF.y, 2.0 * BASE_HALF.z],
            [0.0; 3],
            color,
        ));
        entities.push(cube_entity(
            &format!("{}/tool", r.id),
            &format!("{}/tool", r.id),
            [0.03, 0.16, 0.04],
            [0.0; 3],
            [0.3, 0.3, 0.3, 1.0],
        ));
    }
    let frames = body_frames(&world.objects);
    for (name, size) in &frames {
        entities.push(cube_entity(
            name,
            name,
            *size,
            [0.0; 3],
            [0.8, 0.2, 0.2, 1.0],
        ));
    }
    let scene = json!({"deletions": [], "entities": entities});
    let header = |channel_id, seq: u32, t_s: f64| {
        let ns = (t_s * 1e9).round() as u64;
        mcap::records::MessageHeader {
            channel_id,
            sequence: seq,
            log_time: ns,
            publish_time: ns,
        }
    };
    w.write_to_known_channel(
        &header(c_scene, 0, 0.0),
        &serde_json::to_vec(&scene).expect("json"),
    )?;

    for (seq, rec) in world.records.iter().filter(|r| r.tick % 2 == 0).enumerate() {
        let seq = seq as u32;
        let mut transforms = Vec::new();
        for (r, x) in world.robots.iter().zip(&rec.robots) {
            transforms.push(tf(rec.t_s, &r.id, [x[0], x[1], BASE_Z], yaw_quat(x[2])));
            let (s, c) = x[2].sin_cos();
            let tool = [
                x[0] + c * CARRIAGE_X0,
                x[1] + s * CARRIAGE_X0,
                JAW_Z0 + x[3],
            ];
            transforms.push(tf(rec.t_s, &format!("{}/tool", r.id), tool, yaw_quat(x[2])));
        }
        for ((name, _), b) in frames.iter().zip(&rec.bodies) {
            transforms.push(tf(
                rec.t_s,
                name,
                [b[0], b[1], b[2]],
                [b[3], b[4], b[5], b[6]],
            ));
        }
        w.write_to_known_channel(
            &header(c_tf, seq, rec.t_s),
            &serde_json::to_vec(&json!({"transforms": transforms})).expect("json"),
        )?;
        let robots: Vec<serde_json::Value> = world
            .robots
            .iter()
            .zip(rec.robots.iter().zip(&rec.commands))
            .map(|(r, (x, c))| {
                json!({"id": r.id, "x_m": x[0], "y_m": x[1], "yaw_rad": x[2], "lift_m": x[3], "opening_m": x[4],
                       "jaw_force_n": x[5], "motors_held": x[6] > 0.5,
                       "command": {"v_mps": c[0], "w_radps": c[1], "lift_mode": c[2], "lift_value": c[3], "gripper_mode": c[4], "gripper_value": c[5]}})
            })
            .collect();
        let msg =
            json!({"tick": rec.tick, "t_s": rec.t_s, "robots": robots, "measures": rec.measures});
        w.write_to_known_channel(
            &header(c_world, seq, rec.t_s),
            &serde_json::to_vec(&msg).expect("json"),
        )?;
    }
    w.write_metadata(&mcap::records::Metadata {
        name: "manyhands.world".into(),
        metadata,
    })?;
    w.finish()?;
    Ok(w.into_inner().into_inner())
}

/// The world's stream as CSV: one row per tick, every robot and the main object.
pub fn csv(world: &World) -> String {
    let mut out = String::from("tick,t_s");
    for r in &world.robots {
        let id = &r.id;
        let _ = write!(
            out,
            ",{id}_x_m,{id}_y_m,{id}_yaw_rad,{id}_lift_m,{id}_jaw_force_n,{id}_held"
        );
    }
    out.push_str(
        ",object_x_m,object_y_m,object_z_m,tilt_deg,clearance_m,pivot_shift_m,hinge_deg\n",
    );
    for rec in &world.records {
        let _ = write!(out, "{},{:.3}", rec.tick, rec.t_s);
        for x in &rec.robots {
            let _ = write!(
                out,
                ",{:.5},{:.5},{:.5},{:.5},{:.2},{}",
                x[0], x[1], x[2], x[3], x[5], x[6] as u8
            );
        }
        let b = rec.bodies.first().copied().unwrap_or([0.0; 7]);
        let m = &rec.measures;
        let _ = writeln!(
            out,
            ",{:.5},{:.5},{:.5},{:.3},{:.5},{:.5},{:.3}",
            b[0], b[1], b[2], m.tilt_deg, m.clearance_m, m.pivot_shift_m, m.hinge_deg
        );
    }
    out
}
