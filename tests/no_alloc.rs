//! No heap allocation inside the hot steps, on every kind of robot from one body (the paper
//! scene and the 4-RRR platform scene), checked with a counting global allocator: after a
//! warm-up, every step of the loops below must leave the allocation counter where it was.

use nalgebra::SVector;
use parallel_npd::control::Observation;
use parallel_npd::model::{OpenLoop, Rk4, forward_dynamics};
use parallel_npd::prelude::*;
use parallel_npd::scene::{AnyScene, Prepared, SceneRobot};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;

/// Counts allocations made by the current thread (tests run on several threads).
struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_in(mut f: impl FnMut()) -> u64 {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

/// The scenes every check runs on: a point robot and a platform robot.
const SCENES: [&str; 2] = ["scenes/paper.toml", "scenes/platform/four_rrr.toml"];

fn scenes() -> Vec<AnyScene> {
    SCENES
        .iter()
        .map(|f| parallel_npd::scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join(f)).unwrap())
        .collect()
}

/// A state near the scene's start, moving.
fn moving<R: SceneRobot<D>, const D: usize>(
    p: &Prepared<R, D>,
) -> (SVector<f64, D>, SVector<f64, D>) {
    (
        p.x0(),
        SVector::from_fn(|i, _| 0.05 * (i as f64 + 1.0) * if i % 2 == 0 { 1.0 } else { -1.0 }),
    )
}

fn forward_dynamics_allocations<R: SceneRobot<D>, const D: usize>(p: &Prepared<R, D>) -> u64 {
    let (x, v) = moving(p);
    let tau = [0.1, -0.2, 0.3, -0.1, 0.0, 0.0, 0.0, 0.0];
    let tau = &tau[..p.robot().n()];
    allocations_in(|| {
        for _ in 0..100 {
            std::hint::black_box(forward_dynamics(p.robot(), &x, &v, tau).unwrap());
        }
    })
}

#[test]
fn forward_dynamics_does_not_allocate() {
    for s in scenes() {
        let n = parallel_npd::for_any_scene!(&s, p => forward_dynamics_allocations(p));
        assert_eq!(
            n,
            0,
            "{}: forward dynamics allocated {n} times in 100 calls",
            s.name()
        );
    }
}

fn rk4_allocations<R: SceneRobot<D>, const D: usize>(p: &Prepared<R, D>) -> u64 {
    let mut system = OpenLoop::new(p.robot().clone(), &[0.0; 8][..p.robot().n()]);
    let mut rk = Rk4::new(2 * D);
    let mut y: Vec<f64> = p
        .x0()
        .iter()
        .copied()
        .chain(std::iter::repeat_n(0.0, D))
        .collect();
    rk.step(&mut system, 0.0, &mut y, 1e-3).unwrap();
    allocations_in(|| {
        for k in 0..100 {
            rk.step(&mut system, k as f64 * 1e-3, &mut y, 1e-3).unwrap();
        }
    })
}

#[test]
fn an_rk4_step_of_eq_8_does_not_allocate() {
    for s in scenes() {
        let n = parallel_npd::for_any_scene!(&s, p => rk4_allocations(p));
        assert_eq!(n, 0, "{}: 100 RK4 steps allocated {n} times", s.name());
    }
}

fn analytic_step_allocations<R: SceneRobot<D>, const D: usize>(p: &Prepared<R, D>) -> u64 {
    let mut sim = p.analytic().unwrap();
    sim.step().unwrap();
    allocations_in(|| {
        for _ in 0..1000 {
            sim.step().unwrap();
        }
    })
}

#[test]
fn the_analytic_rk4_step_with_the_neural_pd_does_not_allocate() {
    for s in scenes() {
        let n = parallel_npd::for_any_scene!(&s, p => analytic_step_allocations(p));
        assert_eq!(
            n,
            0,
            "{}: 1000 analytic steps allocated {n} times",
            s.name()
        );
    }
}

fn neural_pd_allocations<R: SceneRobot<D>, const D: usize>(p: &Prepared<R, D>) -> u64 {
    let mut control = p.controller().unwrap();
    let (x, v) = moving(p);
    let obs = Observation::of(p.robot(), 0.0, x, v, p.target()).unwrap();
    control.sample(&obs).unwrap();
    allocations_in(|| {
        for _ in 0..1000 {
            control.sample(&obs).unwrap();
            control.advance(1e-3);
        }
    })
}

#[test]
fn the_neural_pd_evaluation_does_not_allocate() {
    for s in scenes() {
        let n = parallel_npd::for_any_scene!(&s, p => neural_pd_allocations(p));
        assert_eq!(
            n,
            0,
            "{}: 1000 evaluations of eqs. (18) and (20) allocated {n} times",
            s.name()
        );
    }
}

fn plugin_allocations<R: SceneRobot<D>, const D: usize>(p: &Prepared<R, D>) -> u64 {
    let mut engine = p.engine().unwrap();
    engine.step().unwrap();
    let (world, plugin) = engine.parts_mut();
    let mut no_physics = |plugin: &mut parallel_npd::engine::ControllerPlugin<R::Handles, D>| {
        plugin.before_step(&mut world.bodies, 1e-3).unwrap();
        plugin.after_step(&mut world.bodies).unwrap();
    };
    no_physics(plugin);
    // The plugin's share of a step: sensors, controller, torques on and off.
    allocations_in(|| {
        for _ in 0..1000 {
            no_physics(plugin);
        }
    })
}

/// Around a physics step that does nothing (the modification list already allocated), sensing,
/// the control law and applying torques allocate nothing.
#[test]
fn the_engine_plugin_does_not_allocate() {
    for s in scenes() {
        let n = parallel_npd::for_any_scene!(&s, p => plugin_allocations(p));
        assert_eq!(n, 0, "{}: 1000 plugin calls allocated {n} times", s.name());
    }
}

/// 1000 closed-loop engine steps: the allocations of the plugin and of rapier's own step, and
/// the bodies the torques touch (every base link and the ground).
fn engine_step_allocations<R: SceneRobot<D>, const D: usize>(
    p: &Prepared<R, D>,
) -> (u64, u64, usize) {
    let mut engine = p.engine().unwrap();
    for _ in 0..10 {
        engine.step().unwrap();
    }
    let (world, plugin) = engine.parts_mut();
    let (mut all, mut rapier) = (0, 0);
    for _ in 0..1000 {
        // The closed-loop step of `EngineSim::step`, with rapier's own step counted apart.
        all += allocations_in(|| {
            plugin.before_step(&mut world.bodies, 1e-3).unwrap();
            rapier += allocations_in(|| world.step());
            plugin.after_step(&mut world.bodies).unwrap();
        });
    }
    (all - rapier, rapier, p.robot().n() + 1)
}

#[test]
fn rapier_allocates_in_its_step_and_the_plugin_only_through_rapier_change_tracking() {
    for s in scenes() {
        let (ours, rapier, touched) =
            parallel_npd::for_any_scene!(&s, p => engine_step_allocations(p));
        eprintln!(
            "{}: 1000 engine steps: {ours} allocations in the plugin, {rapier} inside rapier's step",
            s.name()
        );
        // The plugin's allocations are rapier's: `RigidBodySet` hands its list of modified
        // bodies to the pipeline with `mem::take` at every step, so the mutable accesses to the
        // bodies afterwards (taking the torques off) regrow it from empty: once for up to four
        // bodies (the paper robot's three links and ground), twice for up to eight (the
        // 4-RRR's four and ground). Nothing of ours.
        let regrowths = if touched <= 4 { 1 } else { 2 };
        assert_eq!(
            ours,
            regrowths * 1000,
            "{}: the plugin allocated {ours} times in 1000 steps",
            s.name()
        );
        // Recorded for the README's performance section: rapier 0.36 allocates in its step
        // (its solver and island buffers), which this crate does not control.
        assert!(
            rapier > 0,
            "rapier's step stopped allocating: update the README"
        );
    }
}

/// Allocations in 1000 steps of four runs of `p` in SIMD lanes, after a warm-up.
fn lanes_step_allocations<R: SceneRobot<D>, const D: usize>(p: &Prepared<R, D>) -> u64 {
    let sims = (0..4).map(|_| p.analytic().unwrap()).collect();
    let Ok(mut lanes) = parallel_npd::runner::AnalyticLanes::pack(sims) else {
        panic!("{}: the lanes take these runs", p.name());
    };
    for _ in 0..10 {
        lanes.step();
    }
    allocations_in(|| {
        for _ in 0..1000 {
            lanes.step();
        }
    })
}

#[test]
fn four_runs_in_simd_lanes_step_without_allocating() {
    // The neural PD in lanes on both kinds, Slotine-Li in lanes, and a law each lane
    // evaluates by its own loop.
    let mut all = scenes();
    for name in ["baseline_slotine_li.toml", "baseline_pd_gravity.toml"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenes")
            .join(name);
        all.push(parallel_npd::scene::load(&path).unwrap());
    }
    for s in all {
        let n = parallel_npd::for_any_scene!(&s, p => lanes_step_allocations(p));
        assert_eq!(
            n,
            0,
            "{}: 1000 steps in lanes allocated {n} times",
            s.name()
        );
    }
}
