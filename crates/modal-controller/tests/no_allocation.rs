//! The real-time rule "no allocation per step", checked with a counting global allocator.
//!
//! A separate test binary, because the global allocator is process-wide.
#![allow(
    unsafe_code,
    reason = "a GlobalAlloc wrapper is unsafe by definition; it only counts and forwards"
)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use modal_controller::ew_query::{ErgonomicWorkspace, RotationalWorkspace, shapes};
use modal_controller::nalgebra::{Isometry3, Point3, UnitQuaternion};
use modal_controller::{
    BaselineSettings, ClutchController, Controller, ConventionalController, EwQueryPolicy,
    LeaderSample, MultimodalController, MultimodalSettings, Workspaces,
};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards every call unchanged to the system allocator.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the caller upholds `GlobalAlloc::alloc`'s contract, which we pass on.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: as for `dealloc` and `alloc`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn steps_allocate_nothing() {
    let (v, t) = shapes::blob(&shapes::BlobSettings::default());
    let ew = ErgonomicWorkspace::from_mesh(v, t).unwrap();
    let ws = Workspaces {
        translational: &ew,
        device_from_shoulder: Isometry3::identity(),
        rotational: RotationalWorkspace::default(),
    };
    let skipping = MultimodalSettings {
        ew_query: EwQueryPolicy::SkipWhileProvablyInside,
        guidance: modal_controller::haptics::GuidanceSettings {
            passivity: Some(modal_controller::haptics::PassivitySettings::default()),
            damping_n_s_per_m: 5.0,
            ..Default::default()
        },
        ..MultimodalSettings::thesis()
    };
    let mut controllers: [Box<dyn Controller>; 4] = [
        Box::new(MultimodalController::new(skipping, &Isometry3::identity()).unwrap()),
        Box::new(
            MultimodalController::new(MultimodalSettings::default(), &Isometry3::identity())
                .unwrap(),
        ),
        Box::new(
            ConventionalController::new(BaselineSettings::default(), &Isometry3::identity())
                .unwrap(),
        ),
        Box::new(
            ClutchController::new(BaselineSettings::default(), &Isometry3::identity()).unwrap(),
        ),
    ];
    let samples: Vec<LeaderSample> = (0..4000)
        .map(|k| {
            let t = f64::from(k) * 2.5e-4;
            let p = Point3::new(
                0.15 + 0.3 * (t * 3.0).sin(),
                0.3 + 0.3 * (t * 2.0).cos(),
                -0.1 + 0.2 * t.sin(),
            );
            let mut s = LeaderSample::new(
                t,
                p,
                UnitQuaternion::from_euler_angles(0.4 * t.sin(), 0.0, 0.6 * (t * 2.0).sin()),
            );
            if k % 500 == 7 {
                s.position_in_device_m.x = f64::NAN; // faults take the same path: no allocation either
            }
            s
        })
        .collect();
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    let mut forces = 0.0;
    for controller in &mut controllers {
        for s in &samples {
            forces += controller.step(s, &ws, 2.5e-4).leader_wrench.force_n.norm();
            controller.prepare_next(&ws);
        }
        let _ = controller.step_without_sample(&ws, 2.5e-4);
    }
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert_eq!(after - before, 0, "allocations during steps and warm-ups");
    assert!(forces > 0.0, "the trajectory left the EW");
}
