//! Scenes, analyses and fixed fuzzy systems built in code, and the invariants every rig must
//! satisfy (for the placement tests, and the placement bench).

use elumination::geometry::{Quat, Vec3};
use elumination::protocol::{
    Analysis, Colour, Direction, Hue, Setup, StencilInfo, ThresholdMethod, Timing,
};
use elumination::rig::Rig;
use elumination::scene::{
    Body, Camera, LightKind, ObjectKind, Scene, SceneLight, Storyboard, Surface,
};
use elumination::spice::Planner;

pub fn body(name: &str, kind: ObjectKind, pos: [f64; 3], dim: [f64; 3]) -> Body {
    Body {
        name: name.into(),
        kind,
        position: Vec3::from_array(pos),
        rotation: Quat::IDENTITY,
        dimension: Vec3::from_array(dim),
        surface: None,
        emotion: None,
    }
}

/// A 5 m Cornell box (floor at y = 0), one 1.8 m character in the middle, a camera in front
/// looking at it (down -Z), a ceiling light.
pub fn cornell() -> Scene {
    let mut character = body(
        "char_subject",
        ObjectKind::Character,
        [0.0, 0.9, 0.0],
        [0.6, 1.8, 0.4],
    );
    character.emotion = Some(60.0);
    Scene {
        name: "cornell".into(),
        bodies: vec![
            body(
                "pln_floor",
                ObjectKind::Plane,
                [0.0, -0.05, 0.0],
                [5.0, 0.1, 6.0],
            ),
            body(
                "pln_ceiling",
                ObjectKind::Plane,
                [0.0, 5.05, 0.0],
                [5.0, 0.1, 6.0],
            ),
            body(
                "pln_left",
                ObjectKind::Plane,
                [-2.55, 2.5, 0.0],
                [0.1, 5.0, 6.0],
            ),
            body(
                "pln_right",
                ObjectKind::Plane,
                [2.55, 2.5, 0.0],
                [0.1, 5.0, 6.0],
            ),
            body(
                "pln_back",
                ObjectKind::Plane,
                [0.0, 2.5, -3.05],
                [5.0, 5.0, 0.1],
            ),
            body(
                "supp_box",
                ObjectKind::Support,
                [1.2, 0.4, -1.0],
                [0.8, 0.8, 0.8],
            ),
            character,
        ],
        cameras: vec![Camera {
            name: "cam_main".into(),
            position: Vec3::new(0.0, 1.2, 2.8),
            rotation: Quat::look_rotation(
                Vec3::new(0.0, 0.9, 0.0) - Vec3::new(0.0, 1.2, 2.8),
                Vec3::Y,
            ),
            yfov: 50.0,
            active: true,
        }],
        lights: vec![SceneLight {
            name: "lgt_top".into(),
            kind: LightKind::Point,
            position: Vec3::new(0.0, 4.8, 0.0),
            rotation: Quat::look_rotation(-Vec3::Y, Vec3::Z),
            intensity: 8.0,
            colour: [1.0, 1.0, 1.0],
            range: Some(10.0),
            spot_angle: None,
        }],
        storyboard: Storyboard {
            situation: Some(50.0),
            point_of_view: Some(40.0),
            camera_distance: Some(45.0),
            current_intensity: None,
        },
        default_surface: Surface {
            colour: 82.473,
            gloss: 65.0,
            smoothness: 60.0,
        },
    }
}

pub fn analysis(theta: f64, beta: f64, setup: Setup) -> Analysis {
    Analysis {
        source: "test".into(),
        width: 320,
        height: 240,
        timing: None,
        direction: Direction {
            theta,
            beta,
            confidence: 0.9,
            dominant: true,
        },
        entropy: 0.4,
        stencil: StencilInfo {
            threshold: 100,
            foreground: 0.3,
            method: ThresholdMethod::Otsu,
        },
        colour: Colour {
            average: Some([200, 150, 100]),
            chromatic: 0.6,
            hues: vec![
                Hue {
                    degrees: 30.0,
                    weight: 0.7,
                },
                Hue {
                    degrees: 220.0,
                    weight: 0.3,
                },
            ],
        },
        setup,
        raw: None,
        light: None,
    }
}

pub fn timed(mut a: Analysis, time: f64, delta: f64, segment: u32) -> Analysis {
    a.timing = Some(Timing {
        time,
        delta_time: delta,
        frame: (time * 25.0) as u64,
        interpolated: false,
        segment,
    });
    a
}

pub fn three_point(ratio: f64) -> Setup {
    Setup::ThreePoint {
        key_fill_ratio: ratio,
    }
}

/// Decision FIS stand-in: needed intensity 8, spot angle 55 (the real systems are tested
/// where they are wired in).
pub fn fixed_decision(_: &[f64]) -> Vec<f64> {
    vec![8.0, 55.0]
}

/// Bounce FIS stand-in: 40 %.
pub fn fixed_bounce(_: &[f64]) -> Vec<f64> {
    vec![40.0]
}

/// Angle in degrees between a light's forward axis and the direction to its target.
pub fn aim_error_degrees(l: &elumination::rig::RigLight) -> f64 {
    let want = (l.target - l.position).normalized();
    l.rotation
        .forward()
        .dot(want)
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

// The three geometric predicates of the invariants, from their definitions (docs/placement.md)
// and the public geometry types only, independently of the planner's own code.

/// Whether `p` lies inside `body`'s oriented box (its faces included).
pub fn inside_body(body: &Body, p: Vec3) -> bool {
    let local = body.rotation.conjugate().rotate(p - body.position);
    let h = body.dimension * 0.5;
    local.x.abs() <= h.x.abs() && local.y.abs() <= h.y.abs() && local.z.abs() <= h.z.abs()
}

/// Depth of `p` along the camera's view axis (metres in front of the camera).
pub fn camera_depth(camera: &Camera, p: Vec3) -> f64 {
    (p - camera.position).dot(camera.rotation.forward())
}

/// Depth of the deepest corner of any body's axis-aligned bounds seen from `camera`
/// (infinite when there is no body).
pub fn rearmost_depth(camera: &Camera, bodies: &[Body]) -> f64 {
    let mut deepest = if bodies.is_empty() {
        f64::INFINITY
    } else {
        f64::NEG_INFINITY
    };
    for b in bodies {
        let bb = b.bounds();
        for x in [bb.min.x, bb.max.x] {
            for y in [bb.min.y, bb.max.y] {
                for z in [bb.min.z, bb.max.z] {
                    deepest = deepest.max(camera_depth(camera, Vec3::new(x, y, z)));
                }
            }
        }
    }
    deepest
}

/// Every invariant the issue asks of a rig on a scene.
pub fn assert_rig_invariants(scene: &Scene, planner: &Planner, rig: &Rig) {
    let room = planner.room();
    let camera = planner.camera();
    let rear = rearmost_depth(camera, &scene.bodies);
    assert!(!rig.lights.is_empty());
    for l in &rig.lights {
        assert!(
            room.contains(l.position),
            "{} outside the room: {:?}",
            l.name,
            l.position
        );
        for b in &scene.bodies {
            assert!(
                !inside_body(b, l.position),
                "{} inside {}: {:?}",
                l.name,
                b.name,
                l.position
            );
        }
        assert!(
            camera_depth(camera, l.position) <= rear + 1e-9,
            "{} behind the rearmost object",
            l.name
        );
        let err = aim_error_degrees(l);
        assert!(err < 0.5, "{} aims {err} degrees off", l.name);
        assert!(l.position.distance(l.target) <= l.range + 1e-9);
        assert!(l.colour.iter().all(|c| (0.0..=1.0).contains(c)));
    }
}

/// Position of `p` relative to `target` in the camera's image axes (right, up).
pub fn image_offset(camera: &Camera, target: Vec3, p: Vec3) -> (f64, f64) {
    let right = camera.rotation.rotate(Vec3::X);
    let up = camera.rotation.rotate(Vec3::Y);
    let d = p - target;
    (d.dot(right), d.dot(up))
}
