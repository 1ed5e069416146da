//! Steps a native batch of single-agent or team envs on the random scenario, its plants in shared
//! worlds or one world per env, on one thread by default, and prints env-steps per second: a
//! workload to count instructions with callgrind, where wall-clock ratios on a shared machine are
//! noise. `cargo run --release -p tandemlift-tasks --example batch_worlds -- shared|per_env
//! [envs] [steps] [action_repeat] [single|team] [threads]` (defaults 64, 20, 1, single, 1). Run
//! it with 0 steps too: the difference of the two counts is the steps' own, without the
//! construction and the resets.

use std::time::Instant;
use tandemlift_tasks::rl::batch::{Autoreset, EnvBatch, StepOutput, Worlds};
use tandemlift_tasks::rl::config::{EnvConfig, Role, RANDOM_SCENARIO};
use tandemlift_tasks::rl::env::{Agents, Single};
use tandemlift_tasks::rl::team::{Team, TeamConfig};
use tandemlift_tasks::TaskError;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let worlds = Worlds::parse(args.get(1).map_or("shared", String::as_str))?;
    let arg = |i: usize, default: usize| -> Result<usize, std::num::ParseIntError> {
        args.get(i).map_or(Ok(default), |s| s.parse())
    };
    let (n, steps, repeat) = (arg(2, 64)?, arg(3, 20)?, arg(4, 1)?);
    let mut config = EnvConfig::new(Role::Leader);
    config.scenario = RANDOM_SCENARIO.to_string();
    config.agent.action_repeat = repeat;
    let kind = args.get(5).map_or("single", String::as_str);
    let threads = arg(6, 1)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let rate = pool.install(|| match kind {
        "single" => fly::<Single>(&config, n, steps, worlds),
        "team" => {
            let team = TeamConfig {
                shared: config.clone(),
                ..TeamConfig::default()
            };
            fly::<Team>(&team, n, steps, worlds)
        }
        other => Err(TaskError::invalid(
            "kind",
            format!("`{other}`: single or team"),
        )),
    })?;
    println!(
        "{kind}, {} worlds, {n} envs, {steps} steps of {repeat} period(s), {threads} thread(s): \
         {rate:.0} env-steps/s",
        worlds.name()
    );
    Ok(())
}

fn fly<A: Agents>(
    config: &A::Config,
    n: usize,
    steps: usize,
    worlds: Worlds,
) -> Result<f64, TaskError> {
    let mut b = EnvBatch::<A>::with_worlds(n, config, Autoreset::NextStep, 0, worlds)?;
    let mut obs = vec![0f32; n * b.obs_dim()];
    let mut info = vec![0f64; n * b.info_dim()];
    let seeds: Vec<Option<u64>> = (0..n as u64).map(Some).collect();
    b.reset(&seeds, None, &mut obs, &mut info)?;
    let agents = b.agents();
    let (mut rewards, mut terminated, mut truncated) =
        (vec![0f64; n * agents], vec![false; n], vec![false; n]);
    let actions: Vec<f32> = (0..2 * agents * n)
        .map(|i| ((i as f32) * 0.37).sin())
        .collect();
    let start = Instant::now();
    for _ in 0..steps {
        b.step(
            &actions,
            &vec![false; agents],
            StepOutput {
                obs: &mut obs,
                rewards: &mut rewards,
                terminated: &mut terminated,
                truncated: &mut truncated,
                info: &mut info,
                final_obs: None,
                reset: None,
            },
        )?;
    }
    Ok((steps * n) as f64 / start.elapsed().as_secs_f64())
}
