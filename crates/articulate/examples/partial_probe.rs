//! Developer aid (scratch): the partial bodies of simulated trials, and what their features
//! follow. `partial_probe FAMILY SEED..`
use articulate::pipeline::{self, PipelineParams};
use articulate_sim::{Body, Scene};
use articulate_track::GrayImage;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let fam = &args[1];
    for s in &args[2..] {
        let seed: u64 = s.parse().unwrap();
        let spec = articulate::eval::scene_spec(fam).expect("family");
        let mut scene = Scene::new(&spec, seed).expect("scene");
        let mut frames = scene.explore().expect("explore");
        if std::env::var("CUT").is_ok() {
            let cut = articulate_sim::push_starts(&spec)[1];
            frames.truncate(cut);
        }
        let truth = scene.truth();
        let mut params = PipelineParams::default();
        params.graph.partial = true;
        params.hcs.partial_bodies = true;
        let out = pipeline::run(
            || Ok(frames.iter().map(|f| Ok(GrayImage::from_rgb8(f)))),
            "sim",
            spec.width,
            spec.height,
            &params,
            None,
        )
        .expect("pipeline");
        let g = &out.joints.bodies.graph;
        let nf = g.frames as usize;
        for b in &out.joints.bodies.bodies {
            if b.observed_frames as usize == nf {
                continue;
            }
            let f = b.observed_frames as usize;
            let mut labels = std::collections::BTreeMap::new();
            for &v in &b.vertices {
                let p = g.features[v as usize].positions[0];
                let p0 = [p[0] as f64, p[1] as f64];
                let l0 = match truth.body_at(0, p0[0], p0[1]) {
                    Body::Link(l) => format!("link{l}"),
                    _ => "table".into(),
                };
                // error at the last observed frame against the frame-0 body's motion
                let q = truth.track_point(0, p0, f - 1).unwrap_or([f64::NAN; 2]);
                let e = g.features[v as usize].positions[f - 1];
                let err = ((q[0] - e[0] as f64).powi(2) + (q[1] - e[1] as f64).powi(2)).sqrt();
                let id = g.features[v as usize].id;
                let tr = out.tracks.tracks.iter().find(|t| t.id == id).unwrap();
                let st = tr
                    .end
                    .map_or("alive".to_string(), |(fr, s)| format!("{}@{fr}", s.name()));
                let last = tr.positions[tr.positions.len() - 1];
                let under = match truth.body_at(f - 1, e[0] as f64, e[1] as f64) {
                    Body::Manipulator => "arm",
                    Body::Link(_) => "link",
                    Body::Table => "table",
                };
                let k = format!(
                    "{l0}{} on {under} {st} end ({:.0},{:.0})",
                    if err < 1.5 { "" } else { "(off)" },
                    last[0],
                    last[1]
                );
                *labels.entry(k).or_insert(0) += 1;
            }
            let partial = b
                .vertices
                .iter()
                .filter(|&&v| (v as usize) >= g.complete_len())
                .count();

            // For each member: the body of its nearest frame-0 feature among complete bodies'.
            let of = out.joints.bodies.body_of_vertex();
            let nearest: Vec<String> = b
                .vertices
                .iter()
                .map(|&v| {
                    let p = g.features[v as usize].positions[0];
                    let mut best = (f32::INFINITY, u32::MAX);
                    for (u, f) in g.features.iter().enumerate() {
                        if let Some(k) = of[u] {
                            if k == b.id
                                || out.joints.bodies.bodies[k as usize].observed_frames < g.frames
                            {
                                continue;
                            }
                            let q = f.positions[0];
                            let d = (p[0] - q[0]).hypot(p[1] - q[1]);
                            if d < best.0 {
                                best = (d, k);
                            }
                        }
                    }
                    format!("{}@{:.0}", best.1, best.0)
                })
                .collect();
            println!("   nearest complete-body feature per member: {nearest:?}");
            let rel: Vec<String> = out
                .joints
                .pairs
                .iter()
                .filter(|p| p.bodies.contains(&b.id))
                .map(|p| {
                    let o = if p.bodies[0] == b.id {
                        p.bodies[1]
                    } else {
                        p.bodies[0]
                    };
                    format!(
                        "{o}:{} rigid {:.2} free {:.2} motion {:.1}",
                        p.relation.name(),
                        p.rms_px.rigid,
                        p.rms_px.free,
                        p.relative_motion_px
                    )
                })
                .collect();
            println!(
                "{fam} {seed} body {} observed {f}/{nf}: {} features ({partial} partial) {labels:?} rel {rel:?} background {:?}",
                b.id,
                b.vertices.len(),
                out.model.background
            );
        }
    }
}
