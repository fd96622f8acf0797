//! Developer aid (scratch): the shape of each learned body's frame-0 features (their spread
//! along and across their principal axis) against what the scorer says the body is.
//! `shape_probe OBJECT_OR_FAMILY SEED..`
use articulate::eval;
use articulate::pipeline::PipelineParams;
use articulate_sim::Scene;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let object = &args[1];
    for s in &args[2..] {
        let seed: u64 = s.parse().unwrap();
        let spec = eval::scene_spec(object).expect("object or family");
        let mut scene = Scene::new(&spec, seed).expect("scene");
        let frames = scene.explore().expect("explore");
        let truth = scene.truth();
        let out = eval::learn_frames(&frames, "sim", &spec, &PipelineParams::default())
            .expect("pipeline");
        let score = eval::score_output(&out, &truth).expect("score");
        let g = &out.joints.bodies.graph;
        for (k, b) in out.joints.bodies.bodies.iter().enumerate() {
            let pts: Vec<[f64; 2]> = b
                .vertices
                .iter()
                .map(|&v| {
                    let p = g.features[v as usize].positions[0];
                    [p[0] as f64, p[1] as f64]
                })
                .collect();
            let n = pts.len() as f64;
            let c = [
                pts.iter().map(|p| p[0]).sum::<f64>() / n,
                pts.iter().map(|p| p[1]).sum::<f64>() / n,
            ];
            let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
            for p in &pts {
                let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
                sxx += dx * dx / n;
                sxy += dx * dy / n;
                syy += dy * dy / n;
            }
            let tr = sxx + syy;
            let det = sxx * syy - sxy * sxy;
            let disc = (tr * tr / 4.0 - det).max(0.0).sqrt();
            let (major, minor) = ((tr / 2.0 + disc).sqrt(), (tr / 2.0 - disc).max(0.0).sqrt());
            let vs_bg: Vec<String> = out
                .joints
                .pairs
                .iter()
                .filter(|p| p.bodies.contains(&b.id))
                .map(|p| format!("{:.0}", p.relative_motion_px))
                .collect();
            println!(
                "{object} {seed} body {k} {:?} n {} major {:.1} minor {:.1} ok {} motions {:?}",
                score.body_labels.get(k),
                pts.len(),
                major,
                minor,
                score.structure_correct,
                vs_bg
            );
        }
    }
}
