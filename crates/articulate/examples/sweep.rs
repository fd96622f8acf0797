//! Developer aid: structure success over seeds with parameter overrides from the environment
//! (NFEAT, MINDIST, WINDOW, GRID=cols x rows, SHARE, NORECLUSTER, RECLUSTER, ADOPT, NOFOCUS,
//! FOCUS_MD, FOCUS_N, FOCUS_R). `cargo run --release -p articulate --example sweep -- OBJ1,OBJ2 SEEDS`

use articulate::eval;
use articulate::pipeline::PipelineParams;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let objects: Vec<String> = args
        .get(1)
        .map_or("scissors".into(), |s| s.clone())
        .split(',')
        .map(String::from)
        .collect();
    let seeds: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(6);
    let mut p = PipelineParams::default();
    if let Ok(v) = std::env::var("NFEAT") {
        p.track.max_features = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("MINDIST") {
        p.track.min_distance = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("SHARE") {
        p.track.grid_share = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("WINDOW") {
        p.track.window = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("GRID") {
        let (c, r) = v.split_once('x').unwrap();
        p.track.spread = articulate_track::Spread::Grid {
            cols: c.parse().unwrap(),
            rows: r.parse().unwrap(),
        };
    }
    if std::env::var("NORECLUSTER").is_ok() {
        p.hcs.recluster_noise = false;
    }
    if std::env::var("RECLUSTER").is_ok() {
        p.hcs.recluster_noise = true;
    }
    if std::env::var("ADOPT").is_ok() {
        p.hcs.singleton_adoption = true;
    }
    if std::env::var("NOFOCUS").is_ok() {
        p.track.focus.enabled = false;
    }
    if let Ok(v) = std::env::var("FOCUS_MD") {
        p.track.focus.min_distance = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("FOCUS_N") {
        p.track.focus.max_features = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("FOCUS_R") {
        p.track.focus.radius_windows = v.parse().unwrap();
    }
    let report = |t: &eval::Trial| {
        if let Some(s) = &t.score {
            if !s.structure_correct {
                eprintln!("{} {}: {:?}", t.object, t.seed, s.problems);
            }
        }
    };
    let trials = eval::run_trials(&objects, 0..seeds, &p, None, &report).unwrap();
    print!("{}", eval::structure_table(&trials));
}
