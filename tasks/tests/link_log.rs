//! A learning environment keeps no link log: a team with the widest learned channel, sending at
//! every period over a link with latency and losses, holds no more after thousands of steps than
//! after one (the log is kept only by a run that records its trace, which writes it).

use tandemlift_tasks::rl::config::KeywordValue;
use tandemlift_tasks::rl::team::{TeamConfig, TeamEnv};
use tandemlift_tasks::scenarios::limits::MAX_MESSAGE_SIZE;

/// figure8 over a link at every outer period (100 Hz), 20 ms late, losing a tenth.
fn linked_figure8() -> String {
    let dir = std::env::temp_dir().join(format!("tl-link-log-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("figure8_link.toml");
    std::fs::write(
        &path,
        "extends = \"figure8\"\n\n[link]\nenabled = true\nrate_hz = 100.0\nlatency = 0.02\n\
         drop_probability = 0.1\n",
    )
    .unwrap();
    path.display().to_string()
}

#[test]
fn a_team_episode_with_a_channel_keeps_no_link_log() {
    let mut c = TeamConfig::default();
    let set = |c: &mut TeamConfig, name: &str, v: KeywordValue| c.set_keyword(name, v).unwrap();
    set(&mut c, "scenario", KeywordValue::Str(linked_figure8()));
    set(
        &mut c,
        "message_size",
        KeywordValue::Int(MAX_MESSAGE_SIZE as u64),
    );
    set(&mut c, "action_repeat", KeywordValue::Int(1));
    let mut team = TeamEnv::new(&c, 0).unwrap();
    let mut row = vec![0.0; team.obs_dim()];
    team.reset(Some(1), &mut row).unwrap();
    let action = |k: usize| {
        let mut a = vec![0.0f32; 2 + MAX_MESSAGE_SIZE];
        for (j, x) in a.iter_mut().enumerate().skip(2) {
            *x = ((k + j) as f32 * 0.1).sin();
        }
        a
    };
    // 40 s of flight: 8,000 messages sent, of 16 numbers each.
    for k in 0..4_000 {
        let (l, f) = (action(k), action(k + 7));
        let step = team.step([Some(&l), Some(&f)], &mut row).unwrap();
        assert!(
            !(step.ending.terminated || step.ending.truncated),
            "the episode ended at step {k}"
        );
        let link = team.core().closed_loop().unwrap().link().unwrap();
        assert!(
            link.log().is_empty() && link.channel_log().is_empty(),
            "step {k}"
        );
    }
    // Messages did pass: the follower's observation ends with the leader's last message's age.
    let age = *row.last().unwrap();
    assert!(age > 0.0 && age < 0.2, "{age}");
}
