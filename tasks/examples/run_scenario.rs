//! Runs a named scenario with the baseline and prints its metrics as JSON, with the wall time.
//! `cargo run --release -p tandemlift-tasks --example run_scenario -- figure8 [seed] [trace.csv]`
//! Several seeds (`figure8 0,1,2`) fly together, their plants in one shared Rapier world
//! ([`fly_to_end`]: each run the bits of its run alone), and print a JSON array of their metrics
//! in seed order; the diagnostics below that change how a run is flown (`TL_SQUARE`, `TL_HOLD`,
//! `TL_DIAG`, a trace file) take one seed.
//! With `TL_HOLD=1` both stacks command zero horizontal force (a hover check of the low level).
//! Diagnostics: `TL_GAINS="name=value,..."` sets [`StackTuning`] numbers by name (the cable
//! loop's field names, `attitude_wn`/`attitude_zeta`/`attitude_rate_ff` and the UKF tuning's),
//! `TL_LEADER="k1,k2,k3,k_v,k_w"`, `TL_FOLLOWER="k_F1,k_F2,k_d,b_d,M_d"` (both over the default
//! `tuned` gain set, so given for the simulation payload: the gain rule carries them to a task
//! file's payload), `TL_SENSORS=none|paper`, `TL_ZERO=leader|follower` (that stack commands
//! zero horizontal force while the other flies), `TL_SQUARE="who,fx,fy,period"` (a square
//! wave of force on stack `who`, 0 leader / 1 follower, from t = 1 s to 6 s: the force loop in
//! isolation) and `TL_DIAG=file.csv` (t, true F_L xy, UKF 1's F_L xy, UKF 2's p_c1, v_c1, a_c1
//! errors xy per outer step), `TL_TRUE_ESTIMATES=1` (both stacks act on ground truth instead of
//! their UKFs' estimates: the ablation of `ClosedLoop::use_true_estimates`).
//!
//! [`StackTuning`]: tandemlift_baselines::stack::StackTuning
//! [`fly_to_end`]: tandemlift_tasks::closed_loop::together::fly_to_end

use tandemlift_baselines::stack::ForceOverride;
use tandemlift_tasks::closed_loop::together::fly_to_end;
use tandemlift_tasks::closed_loop::ClosedLoop;
use tandemlift_tasks::scenarios;
use tandemlift_tasks::trace::COLUMNS;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map(String::as_str).unwrap_or("figure8");
    let seeds: Vec<u64> = match args.get(2) {
        Some(s) => s.split(',').map(|x| x.parse()).collect::<Result<_, _>>()?,
        None => vec![0],
    };
    let seed = seeds[0];
    let mut task = scenarios::by_name(name)?;
    // Tuning knob: TL_GAINS="name=value,..." over the cable-loop gains.
    if let Ok(g) = std::env::var("TL_GAINS") {
        let tuning = &mut task.tuning;
        let (c, a, u) = (
            &mut tuning.cable_loop,
            &mut tuning.attitude,
            &mut tuning.ukf,
        );
        for kv in g.split(',') {
            let (k, v) = kv.split_once('=').ok_or("TL_GAINS wants name=value")?;
            let v: f64 = v.parse()?;
            match k {
                "align_kp" => c.align_kp = v,
                "align_kd" => c.align_kd = v,
                "follower_align_kp" => c.follower_align_kp = v,
                "follower_align_kd" => c.follower_align_kd = v,
                "altitude_kp" => c.altitude_kp = v,
                "altitude_kd" => c.altitude_kd = v,
                "follower_velocity_tau" => c.follower_velocity_tau = v,
                "accel_ff_weight" => c.accel_ff_weight = v,
                "offset_source" => c.offset_source = v,
                "attitude_wn" => a.wn = v,
                "track_ff" => c.track_ff = v,
                "track_kv" => c.track_kv = v,
                "ff_follower_tau" => c.ff_follower_tau = v,
                "attitude_rate_ff" => a.rate_ff = v != 0.0,
                "motor_model" => u.motor_model = v != 0.0,
                "attitude_zeta" => a.zeta = v,
                "force_process" => u.force_process = v,
                "ff_follower" => c.ff_follower = v,
                "uav_velocity_process" => u.uav_velocity_process = v,
                "p1_position_process" => u.p1_position_process = v,
                "p1_velocity_process" => u.p1_velocity_process = v,
                "p1_accel_process" => u.p1_accel_process = v,
                "p1_rate_tau" => u.p1_rate_tau = v,
                "p1_rate_dot_tau" => u.p1_rate_dot_tau = v,
                other => return Err(format!("unknown gain {other}").into()),
            }
        }
    }
    if let Ok(g) = std::env::var("TL_LEADER") {
        let v: Vec<f64> = g.split(',').map(|x| x.parse()).collect::<Result<_, _>>()?;
        let k = &mut task.leader.gains;
        [k.k1, k.k2, k.k3, k.k_v, k.k_w] = [v[0], v[1], v[2], v[3], v[4]];
    }
    if let Ok(g) = std::env::var("TL_FOLLOWER") {
        let v: Vec<f64> = g.split(',').map(|x| x.parse()).collect::<Result<_, _>>()?;
        let k = &mut task.follower.gains;
        [k.k_f1, k.k_f2, k.k_d, k.b_d, k.m_d] = [v[0], v[1], v[2], v[3], v[4]];
    }
    if let Ok(o) = std::env::var("TL_OUTER") {
        task.timing.outer_steps = o.parse()?;
    }
    if let Ok(p) = std::env::var("TL_SENSORS") {
        task.world.sensors = tandemlift_env::sensors::SensorConfig::preset(&p)?;
    }
    let true_estimates = std::env::var("TL_TRUE_ESTIMATES").is_ok();
    let hold = std::env::var("TL_HOLD").is_ok();
    // TL_ZERO=leader|follower: that stack commands zero horizontal force, the other flies.
    let zero = ForceOverride::Replace(nalgebra::Vector2::zeros());
    let which = std::env::var("TL_ZERO").unwrap_or_default();
    let (la, fa) = match which.as_str() {
        "leader" => (zero, ForceOverride::None),
        "follower" => (ForceOverride::None, zero),
        _ => (ForceOverride::None, ForceOverride::None),
    };
    if seeds.len() > 1 {
        let one_only = ["TL_SQUARE", "TL_DIAG"];
        if hold || args.get(3).is_some() || one_only.iter().any(|v| std::env::var(v).is_ok()) {
            return Err("TL_HOLD, TL_SQUARE, TL_DIAG and a trace file take one seed".into());
        }
        let mut runs = seeds
            .iter()
            .map(|s| {
                let mut run = ClosedLoop::new(&task, *s)?;
                run.use_true_estimates(true_estimates);
                Ok(run)
            })
            .collect::<Result<Vec<_>, tandemlift_tasks::TaskError>>()?;
        let start = std::time::Instant::now();
        fly_to_end(&mut runs, la, fa);
        let wall = start.elapsed().as_secs_f64();
        let metrics: Vec<_> = runs.iter().map(ClosedLoop::metrics).collect();
        println!("{}", serde_json::to_string_pretty(&metrics)?);
        let simulated: f64 = runs.iter().map(ClosedLoop::time).sum();
        eprintln!(
            "simulated {} runs, {simulated:.1} s in {wall:.2} s wall: {:.0}x real time",
            runs.len(),
            simulated / wall
        );
        return Ok(());
    }
    let mut run = ClosedLoop::new(&task, seed)?;
    run.use_true_estimates(true_estimates);
    let start = std::time::Instant::now();
    let mut diag_rows = String::new();
    let want_diag = std::env::var("TL_DIAG").is_ok();
    let square: Option<Vec<f64>> = match std::env::var("TL_SQUARE") {
        Ok(g) => Some(g.split(',').map(|x| x.parse()).collect::<Result<_, _>>()?),
        Err(_) => None,
    };
    if let Some(v) = square.filter(|v| v.len() == 4) {
        // TL_SQUARE="who(0 leader,1 follower),amp_x,amp_y,period": square-wave force on one stack,
        // zero horizontal force on the other.
        let zero = ForceOverride::Replace(nalgebra::Vector2::zeros());
        while !run.done() && run.time() < 6.0 {
            let t = run.time();
            let sgn = if t < 1.0 {
                0.0
            } else if ((t - 1.0) / (0.5 * v[3])) as i64 % 2 == 0 {
                1.0
            } else {
                -1.0
            };
            let f = ForceOverride::Replace(nalgebra::Vector2::new(v[1] * sgn, v[2] * sgn));
            if v[0] == 0.0 {
                run.step_period(f, zero)?;
            } else {
                run.step_period(zero, f)?;
            }
            if want_diag {
                diag(&run, &mut diag_rows);
            }
        }
    } else if hold {
        let zero = ForceOverride::Replace(nalgebra::Vector2::zeros());
        while !run.done() && run.time() < 20.0 {
            run.step_period(zero, zero)?;
        }
    } else {
        while !run.done() {
            run.step_period(la, fa)?;
            if want_diag {
                diag(&run, &mut diag_rows);
            }
        }
    }
    let wall = start.elapsed().as_secs_f64();
    println!("{}", serde_json::to_string_pretty(&run.metrics())?);
    eprintln!(
        "simulated {:.1} s in {:.2} s wall: {:.0}x real time",
        run.time(),
        wall,
        run.time() / wall
    );
    if let Ok(path) = std::env::var("TL_DIAG") {
        std::fs::write(path, diag_rows)?;
    }
    if let Some(path) = args.get(3) {
        let mut out = COLUMNS.join(",") + "\n";
        for row in &run.trace().rows {
            let vals: Vec<String> = row.values().iter().map(|v| format!("{v:.6}")).collect();
            out += &(vals.join(",") + "\n");
        }
        std::fs::write(path, out)?;
    }
    Ok(())
}

/// One diagnostic row: true and estimated leader cable force, c1 position/velocity errors.
fn diag(run: &ClosedLoop, out: &mut String) {
    let tr = run.truth();
    let lt = run.leader_telemetry();
    let (Some(own), Some(pe)) = (lt.own, lt.payload) else {
        return;
    };
    let f = tr.leader_cable.force_on_payload;
    let ep = pe.p_c1 - tr.c1_position;
    let ev = pe.v_c1 - tr.c1_velocity;
    let ea = pe.a_c1 - tr.payload.acceleration;
    out.push_str(&format!(
        "{:.3},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}\n",
        tr.time, f.x, f.y, own.force.x, own.force.y, ep.x, ep.y, ev.x, ev.y, ea.x, ea.y
    ));
}
