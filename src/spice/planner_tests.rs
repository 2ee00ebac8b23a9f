//! The planner's derived decision-FIS inputs: moved here from the integration suite
//! (`tests/suite/placement/fixtures.rs`), because the check needs `spice::intensity`, which
//! is internal.

use crate::scene;
use crate::spice::{self, intensity, Options, Planner, Systems};

fn shipped() -> Systems<'static> {
    Systems {
        bounce: spice::bounce::system(),
        decision: spice::decision::system(),
    }
}

#[test]
fn default_scene_without_storyboard_values_derives_them() {
    let s = scene::cornell_box();
    assert!(s.storyboard.current_intensity.is_none());
    let planner = Planner::new(&s, shipped(), Options::default()).unwrap();
    let t = &planner.targets()[0];
    let derived = s.derived_storyboard();
    assert_eq!(Some(t.inputs[1]), derived.point_of_view);
    assert_eq!(Some(t.inputs[3]), derived.camera_distance);
    assert_eq!(t.inputs[2], intensity::current_intensity(t.surface.total()));
    assert!(
        t.surface.direct > 0.0 && t.surface.bounced > 0.0,
        "{:?}",
        t.surface
    );
}
