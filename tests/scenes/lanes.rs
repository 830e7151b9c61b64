//! Four analytic runs in SIMD lanes (`AnalyticLanes`) against the same runs one at a time, on
//! point robots and on platforms: every recorded value equal within 1e-12 (m, rad, N m),
//! faults per lane with the scalar run's kind and time, and a lane's values its own whichever
//! runs share its core.

use parallel_npd::robot::{PlatformRobot, Robot};
use parallel_npd::runner::{AnalyticLanes, AnalyticSim, Collector, ModelKind, Simulation, Stop};
use parallel_npd::runner::{SampleSink, Trace};
use parallel_npd::scene::{AnyScene, Prepared, SceneRobot, parse};

/// The tuned neural PD (`scenes/tuned.toml`) believing its links `err` longer and starting at
/// `x0`, with `controller` added to its `[controller]`.
fn tuned(err: f64, x0: [f64; 2], controller: &str) -> Prepared<Robot, 2> {
    let text = format!(
        "description = \"lanes\"\n[robot]\npreset = \"paper\"\n[estimate]\nrelative_error = {err}\n\
         [initial]\nx = [{}, {}]\n[target]\nx = [0.1, 0.24]\n[controller]\nlaw = \"neural_pd\"\n\
         kp = 400.0\nkd = 0.5\nkv = 20.0\nkappa1 = 0.1\nkappa2 = 0.3\nmu = 2.0\n\
         network = {{ layout = \"diagonal\", neurons = 8, span = 10.0, width = 5.0 }}\n{controller}\n\
         [simulation]\nmodel = \"analytic\"\ndt = 0.001\nduration = 2.0\n",
        x0[0], x0[1]
    );
    match parse(&text, "lanes.toml").unwrap() {
        AnyScene::Point(p) => p,
        _ => panic!("a point robot"),
    }
}

/// The tuned 4-RRR (`scenes/platform/four_rrr_step.toml`) believing its links `err` longer
/// and starting at `x0`, with `controller` added to its `[controller]`.
fn platform(err: f64, x0: [f64; 3], controller: &str) -> Prepared<PlatformRobot, 3> {
    let text = format!(
        "description = \"lanes\"\n[robot]\npreset = \"four_rrr\"\n[estimate]\nrelative_error = {err}\n\
         [initial]\nx = [{}, {}, {}]\n[target]\nx = [0.01, 0.01, 0.1]\n[controller]\n\
         law = \"neural_pd\"\nkp = [2000.0, 2000.0, 4.0]\nkd = 1.0\nkv = 200.0\nkappa1 = 0.001\n\
         kappa2 = 0.001\nmu = 5.0\n\
         network = {{ layout = \"diagonal\", neurons = 8, span = 10.0, width = 5.0 }}\n{controller}\n\
         [simulation]\nmodel = \"analytic\"\ndt = 0.001\nduration = 1.0\n",
        x0[0], x0[1], x0[2]
    );
    match parse(&text, "lanes.toml").unwrap() {
        AnyScene::Platform(p) => p,
        _ => panic!("a platform robot"),
    }
}

fn scalar<R: SceneRobot<D>, const D: usize>(
    scene: &Prepared<R, D>,
    duration: f64,
    every: usize,
) -> (Trace<D>, Stop) {
    let mut sim = scene.analytic().unwrap();
    let mut sink = Collector::<D>::new(ModelKind::Analytic);
    let end = sim.run_into(duration, every, &mut sink).unwrap();
    (sink.into_trace(), end.stop)
}

fn in_lanes<R: SceneRobot<D>, const D: usize>(
    scenes: &[&Prepared<R, D>],
    duration: f64,
    every: usize,
) -> Vec<(Trace<D>, Stop)> {
    let sims: Vec<AnalyticSim<R, D>> = scenes.iter().map(|s| s.analytic().unwrap()).collect();
    let mut lanes = AnalyticLanes::pack(sims)
        .ok()
        .expect("the lanes take these runs");
    let mut sinks: Vec<Collector<D>> = scenes
        .iter()
        .map(|_| Collector::new(ModelKind::Analytic))
        .collect();
    let mut refs: Vec<&mut dyn SampleSink<D>> = sinks
        .iter_mut()
        .map(|s| s as &mut dyn SampleSink<D>)
        .collect();
    let ends = lanes.run_into(duration, every, &mut refs).unwrap();
    sinks
        .into_iter()
        .map(|s| s.into_trace())
        .zip(ends.into_iter().map(|e| e.stop))
        .collect()
}

/// The largest difference between two traces' recorded values (they must record the same
/// times).
fn largest_difference<const D: usize>(a: &Trace<D>, b: &Trace<D>) -> f64 {
    assert_eq!(a.samples.len(), b.samples.len(), "as many records");
    let mut worst = 0.0_f64;
    for (s, r) in a.samples.iter().zip(&b.samples) {
        assert_eq!(s.t, r.t);
        let pairs =
            s.x.iter()
                .zip(r.x.iter())
                .chain(s.xdot.iter().zip(r.xdot.iter()))
                .chain(s.tau.iter().zip(&r.tau))
                .chain(s.q.iter().zip(&r.q))
                .chain(s.weights.iter().zip(&r.weights))
                .chain([
                    (&s.cond_s, &r.cond_s),
                    (&s.internal_force, &r.internal_force),
                ]);
        for (u, v) in pairs {
            worst = worst.max((u - v).abs());
        }
        assert_eq!(s.saturated, r.saturated);
    }
    worst
}

/// Runs `scenes` in lanes and alone for `duration` s: the same ends, the same records (within
/// 1e-12), and the last two runs beside other neighbours the same bit for bit; the ends.
fn lanes_match_alone<R: SceneRobot<D>, const D: usize>(
    scenes: &[Prepared<R, D>],
    duration: f64,
) -> Vec<Stop> {
    let refs: Vec<&Prepared<R, D>> = scenes.iter().collect();
    let lanes = in_lanes(&refs, duration, 10);
    for (scene, (trace, stop)) in scenes.iter().zip(&lanes) {
        let (alone, alone_stop) = scalar(scene, duration, 10);
        assert_eq!(stop, &alone_stop, "the same end");
        let d = largest_difference(trace, &alone);
        eprintln!("difference {d:e}, {stop:?}");
        assert!(d <= 1e-12, "lanes and scalar differ by {d:e}");
    }
    // Fewer runs than lanes, and one run's lanes as another's neighbour: the same values.
    let two = in_lanes(&refs[2..], duration, 10);
    for (a, b) in two.iter().zip(&lanes[2..]) {
        assert_eq!(
            largest_difference(&a.0, &b.0),
            0.0,
            "a lane's values are its own"
        );
    }
    lanes.into_iter().map(|(_, stop)| stop).collect()
}

#[test]
fn four_runs_in_lanes_record_what_each_records_alone() {
    let scenes = [
        tuned(0.0, [0.147, 0.218], ""),
        tuned(0.05, [0.147, 0.218], ""),
        tuned(-0.1, [0.13, 0.2], ""),
        tuned(0.2, [0.16, 0.23], "torque_limit = [0.4, 0.4, 0.4]"),
    ];
    let stops = lanes_match_alone(&scenes, 2.0);
    assert!(matches!(stops[3], Stop::Fault(_)), "the limited run faults");
    assert!(stops[..3].iter().all(|s| matches!(s, Stop::Finished)));
}

#[test]
fn four_platform_runs_in_lanes_record_what_each_records_alone() {
    let scenes = [
        platform(0.0, [0.0, 0.0, 0.0], ""),
        platform(0.05, [0.0, 0.0, 0.0], ""),
        platform(-0.1, [0.005, -0.004, 0.05], ""),
        platform(
            0.2,
            [0.0, 0.0, 0.0],
            "torque_limit = [0.05, 0.05, 0.05, 0.05]",
        ),
    ];
    // The starved run nears a singularity (cond S past 200 at t = 0.127 s): stopped alone.
    let stops = lanes_match_alone(&scenes, 1.0);
    assert!(matches!(stops[3], Stop::Fault(_)), "the limited run faults");
    assert!(stops[..3].iter().all(|s| matches!(s, Stop::Finished)));
}

/// The paper robot from `x0` to `[0.1, 0.24]` under `controller` (its `[controller]` table and
/// whatever follows it), its estimate `err` off.
fn point_law(err: f64, x0: [f64; 2], controller: &str) -> Prepared<Robot, 2> {
    point_scene(err, x0, "x = [0.1, 0.24]", controller)
}

/// As [`point_law`] with `target` the `[target]` table's contents.
fn point_scene(err: f64, x0: [f64; 2], target: &str, controller: &str) -> Prepared<Robot, 2> {
    let text = format!(
        "description = \"lanes\"\n[robot]\npreset = \"paper\"\n[estimate]\nrelative_error = {err}\n\
         [initial]\nx = [{}, {}]\n[target]\n{target}\n[simulation]\nmodel = \"analytic\"\n\
         dt = 0.001\nduration = 1.0\n[controller]\n{controller}\n",
        x0[0], x0[1]
    );
    match parse(&text, "lanes.toml").unwrap() {
        AnyScene::Point(p) => p,
        _ => panic!("a point robot"),
    }
}

#[test]
fn laws_without_state_run_in_lanes_each_lane_sampling_its_own() {
    // Four different laws in one pack, one behind a camera and a lagging drive with the inner
    // damping loop (its sensor, drive and preload are its own control loop's).
    let scenes = [
        point_law(
            0.05,
            [0.147, 0.218],
            "law = \"pd_gravity\"\nkp = 400.0\nkd = 0.5",
        ),
        point_law(0.0, [0.13, 0.2], "law = \"joint_pd\"\nkq = 15.0\nkd = 0.5"),
        point_law(
            -0.1,
            [0.147, 0.218],
            "law = \"computed_torque\"\nomega = 28.0\nzeta = 1.0\ntorque_limit = [0.5, 0.5, 0.5]",
        ),
        point_law(
            0.1,
            [0.16, 0.23],
            "law = \"pd_gravity\"\nkp = 400.0\nkd = 0.5\n[sensing]\nseed = 3\n\
             camera = { period = 0.005, latency = 2, noise = 1e-4, velocity = { kind = \"difference\", cutoff_hz = 20.0 } }\n\
             [actuation]\nlag = 0.004\ninner_damping = true",
        ),
    ];
    let sims: Vec<AnalyticSim> = scenes.iter().map(|s| s.analytic().unwrap()).collect();
    assert!(
        AnalyticLanes::pack(sims).is_ok(),
        "the lanes take laws without state"
    );
    // Computed torque held to 0.5 N m lets the robot drift until its model (10 % short)
    // cannot reach: a fault of the law at t = 0.113 s, in its lane alone.
    let stops = lanes_match_alone(&scenes, 1.0);
    assert!(matches!(stops[2], Stop::Fault(_)), "{stops:?}");
    assert!(
        [0, 1, 3]
            .iter()
            .all(|&k| matches!(stops[k], Stop::Finished)),
        "{stops:?}"
    );
}

/// Slotine-Li's law as the suite and `scenes/baseline_slotine_li.toml` set it.
const SLOTINE_LI: &str = "law = \"slotine_li\"\nomega = 28.0\nzeta = 1.0\ngamma = 5.0";

#[test]
fn slotine_li_runs_in_lanes_as_alone() {
    // A set point, a circle (the law's reference rates and accelerations), another start and
    // adaptation gain, and a run whose estimate adapts without bound.
    let circle =
        "path = { kind = \"circle\", centre = [0.125, 0.23], radius = 0.015, period = 1.0 }";
    let scenes = [
        point_scene(0.0, [0.147, 0.218], "x = [0.1, 0.24]", SLOTINE_LI),
        point_scene(0.05, [0.14, 0.23], circle, SLOTINE_LI),
        point_scene(
            -0.1,
            [0.13, 0.2],
            "x = [0.1, 0.24]",
            "law = \"slotine_li\"\nomega = 20.0\nzeta = 0.8\ngamma = 50.0",
        ),
        point_scene(
            0.1,
            [0.147, 0.218],
            "x = [0.1, 0.24]",
            "law = \"slotine_li\"\nomega = 28.0\nzeta = 1.0\ngamma = 1e6",
        ),
    ];
    let sims: Vec<AnalyticSim> = scenes.iter().map(|s| s.analytic().unwrap()).collect();
    assert!(
        AnalyticLanes::pack(sims).is_ok(),
        "the lanes take Slotine-Li"
    );
    // The unbounded adaptation throws the robot out of reach at t = 0.0025 s, in its lane
    // alone.
    let stops = lanes_match_alone(&scenes, 1.0);
    assert!(matches!(stops[3], Stop::Fault(_)), "{stops:?}");
    assert!(stops[..3].iter().all(|s| matches!(s, Stop::Finished)));
}

#[test]
fn platform_slotine_li_runs_in_lanes_as_alone() {
    let scenes = [
        platform_law(0.0, [0.0; 3], SLOTINE_LI),
        platform_law(0.05, [0.005, 0.0, 0.05], SLOTINE_LI),
        platform_law(-0.05, [0.0; 3], SLOTINE_LI),
        platform_law(-0.12, [0.0; 3], SLOTINE_LI),
    ];
    let stops = lanes_match_alone(&scenes, 1.0);
    assert!(
        stops.iter().all(|s| matches!(s, Stop::Finished)),
        "{stops:?}"
    );
}

#[test]
fn laws_with_state_behind_a_sensor_run_in_lanes_each_lane_sampling_its_own() {
    // The neural PD behind cameras of different noise, latency and rate (one with a lagging
    // drive): each lane's law sees its own measurement, its weights' rate held from the
    // sample as alone.
    let camera = |seed: u32, period: f64, latency: u32, noise: f64| {
        format!(
            "{NPD}\n[sensing]\nseed = {seed}\ncamera = {{ period = {period}, latency = {latency}, \
             noise = {noise}, velocity = {{ kind = \"difference\", cutoff_hz = 20.0 }} }}"
        )
    };
    let scenes = [
        point_law(0.0, [0.147, 0.218], &camera(3, 0.005, 2, 1e-4)),
        point_law(0.05, [0.13, 0.2], &camera(4, 0.005, 0, 0.0)),
        point_law(-0.1, [0.147, 0.218], &camera(5, 0.002, 1, 3e-5)),
        point_law(
            0.1,
            [0.16, 0.23],
            &format!("{}\n[actuation]\nlag = 0.004", camera(6, 0.005, 4, 1e-4)),
        ),
    ];
    // The lagging, latest camera lets the robot out of reach at t = 0.3485 s, in its lane alone.
    let stops = lanes_match_alone(&scenes, 1.0);
    assert!(matches!(stops[3], Stop::Fault(_)), "{stops:?}");
    assert!(stops[..3].iter().all(|s| matches!(s, Stop::Finished)));
}

#[test]
fn laws_with_state_behind_drives_run_in_lanes_law_and_all() {
    // The neural PD through drive models of different lags, a rate limit and the inner
    // damping loop (the drives are each lane's own, after the law in lanes), and Slotine-Li
    // through a lag: each lane as alone.
    let drives = |law: &str, actuation: &str| format!("{law}\n[actuation]\n{actuation}");
    let npd = [
        point_law(0.0, [0.147, 0.218], &drives(NPD, "lag = 0.004")),
        point_law(
            0.05,
            [0.13, 0.2],
            &drives(NPD, "lag = 0.002\nrate_limit = 20.0"),
        ),
        point_law(
            -0.1,
            [0.147, 0.218],
            &drives(NPD, "lag = 0.003\ninner_damping = true"),
        ),
        point_law(0.1, [0.16, 0.23], NPD),
    ];
    let slotine = [
        point_law(0.0, [0.147, 0.218], &drives(SLOTINE_LI, "lag = 0.002")),
        point_law(0.05, [0.14, 0.23], &drives(SLOTINE_LI, "lag = 0.004")),
        point_law(-0.1, [0.13, 0.2], SLOTINE_LI),
    ];
    // The rate-limited drive lets the robot out of reach at t = 0.3245 s, in its lane alone.
    for (scenes, faulting) in [(&npd[..], Some(1)), (&slotine[..], None)] {
        let sims: Vec<AnalyticSim> = scenes.iter().map(|s| s.analytic().unwrap()).collect();
        assert!(AnalyticLanes::pack(sims).is_ok(), "the lanes take them");
        let stops = lanes_match_alone(scenes, 1.0);
        for (l, stop) in stops.iter().enumerate() {
            let fault = matches!(stop, Stop::Fault(_));
            assert_eq!(fault, faulting == Some(l), "lane {l}: {stop:?}");
        }
    }
}

#[test]
fn laws_with_state_without_a_lane_form_are_given_back() {
    // Slotine-Li resolving within torque limits (an iterative solve), the neural PD with a
    // preload and no sensor (its torque's null-space part added to the law's by the scalar
    // loop at the sample), and a law sampled at every RK4 stage: each runs one at a time.
    let slotine = format!("{SLOTINE_LI}\ntorque_limit = [0.5, 0.5, 0.5]");
    let plain = point_law(0.0, [0.147, 0.218], NPD).analytic().unwrap();
    let given_back = [
        point_law(0.0, [0.147, 0.218], &slotine).analytic().unwrap(),
        point_law(0.0, [0.147, 0.218], &format!("{NPD}\npreload = 0.2"))
            .analytic()
            .unwrap(),
        point_law(0.0, [0.147, 0.218], NPD)
            .analytic()
            .unwrap()
            .with_sampling(parallel_npd::runner::ControlSampling::Continuous)
            .unwrap(),
    ];
    for sim in given_back {
        let pair = vec![sim, point_law(0.0, [0.147, 0.218], NPD).analytic().unwrap()];
        let back = AnalyticLanes::pack(pair).err().expect("given back");
        assert_eq!(back.len(), 2, "both runs returned");
    }
    assert!(AnalyticLanes::pack(vec![plain]).is_ok());
}

/// The tuned neural PD's `[controller]` table.
const NPD: &str = "law = \"neural_pd\"\nkp = 400.0\nkd = 0.5\nkv = 20.0\nkappa1 = 0.1\nkappa2 = 0.3\n\
                   mu = 2.0\nnetwork = { layout = \"diagonal\", neurons = 8, span = 10.0, width = 5.0 }";

/// The 4-RRR from `x0` to `[0.01, 0.01, 0.1]` under `controller`, its estimate `err` off.
fn platform_law(err: f64, x0: [f64; 3], controller: &str) -> Prepared<PlatformRobot, 3> {
    let text = format!(
        "description = \"lanes\"\n[robot]\npreset = \"four_rrr\"\n[estimate]\nrelative_error = {err}\n\
         [initial]\nx = [{}, {}, {}]\n[target]\nx = [0.01, 0.01, 0.1]\n[simulation]\n\
         model = \"analytic\"\ndt = 0.001\nduration = 1.0\n[controller]\n{controller}\n",
        x0[0], x0[1], x0[2]
    );
    match parse(&text, "lanes.toml").unwrap() {
        AnyScene::Platform(p) => p,
        _ => panic!("a platform robot"),
    }
}

#[test]
fn platform_laws_without_state_run_in_lanes() {
    let scenes = [
        platform_law(
            0.05,
            [0.0; 3],
            "law = \"pd_gravity\"\nkp = [2000.0, 2000.0, 4.0]\nkd = 1.0",
        ),
        platform_law(
            0.0,
            [0.005, 0.0, 0.05],
            "law = \"joint_pd\"\nkq = 50.0\nkd = 0.5",
        ),
        platform_law(
            -0.05,
            [0.0; 3],
            "law = \"computed_torque\"\nomega = 28.0\nzeta = 1.0",
        ),
        platform_law(
            0.1,
            [0.0; 3],
            "law = \"augmented_pd\"\nomega = 28.0\nzeta = 1.0",
        ),
    ];
    let stops = lanes_match_alone(&scenes, 1.0);
    assert!(
        stops.iter().all(|s| matches!(s, Stop::Finished)),
        "{stops:?}"
    );
}
