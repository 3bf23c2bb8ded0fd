//! The real-time rule "no allocation per cycle", checked with a counting global allocator over
//! every phase and every supervisor path of `TeleopLoop::step` and `run_paced`.
//!
//! A separate test binary, because the global allocator is process-wide.
#![allow(
    unsafe_code,
    reason = "a GlobalAlloc wrapper is unsafe by definition; it only counts and forwards"
)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicUsize, Ordering};

use modal_controller::ew_query::{ErgonomicWorkspace, shapes};
use modal_controller::nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use modal_controller::{ControllerKind, LeaderSample};
use teleop_runtime::fakes::{FakeBodyTracker, FakeClock, FakeFollower, FakeLeader};
use teleop_runtime::{LoopFault, LoopSettings, Ports, SafetyBox, TeleopLoop};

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

/// The handle at cycle `k`: outside the EW at start, then in, out to the box, a NaN, a stall,
/// a 10 Hz stretch.
fn handle(k: u32) -> Option<LeaderSample> {
    let t = f64::from(k) * 1e-3;
    let x = match k {
        0..100 => 0.15,
        100..1000 => 0.0,
        _ => 0.08,
    };
    let stamp = match k {
        3000..3200 => 2.999,                                   // stalled
        4000..6000 => 4.0 + f64::from((k - 4000) / 100) * 0.1, // 10 Hz
        _ => t,
    };
    let x = if k == 2500 { f64::NAN } else { x };
    (k != 50)
        .then(|| LeaderSample::new(stamp, Point3::new(x, 0.0, 0.0), UnitQuaternion::identity()))
}

#[test]
fn cycles_allocate_nothing() {
    let (v, t) = shapes::axis_aligned_box(
        Point3::new(-0.05, -0.05, -0.05),
        Point3::new(0.05, 0.05, 0.05),
    );
    let ew = ErgonomicWorkspace::from_mesh(v, t).expect("a closed box");
    let start = Isometry3::translation(0.6, 0.0, 0.5);
    let mut settings = LoopSettings::new(ControllerKind::Proposed);
    settings.safety_box = SafetyBox::new(
        Point3::from(start.translation.vector - Vector3::repeat(0.1)),
        Point3::from(start.translation.vector + Vector3::new(0.02, 0.1, 0.1)),
    );
    let ports = Ports {
        leader: FakeLeader::new(),
        follower: FakeFollower::at(start),
        body: FakeBodyTracker::default(),
        clock: FakeClock::default(),
    };
    let mut lp = TeleopLoop::new(settings, &ew, ports).expect("valid settings");
    let mut box_faults = 0;
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    lp.run_paced(|lp, report| {
        box_faults += usize::from(matches!(report.fault, Some(LoopFault::SafetyBox(_))));
        let next = u32::try_from(report.cycle + 1).unwrap_or(u32::MAX);
        lp.ports_mut().leader.sample = handle(next);
        if next >= 6000 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    });
    let allocations = ALLOCATIONS.load(Ordering::Relaxed) - before;
    assert_eq!(allocations, 0, "{allocations} allocations in 6000 cycles");
    assert!(box_faults > 0, "the supervisor's path was taken");
    assert_eq!(lp.timing().step_time.count(), 6000);
}
