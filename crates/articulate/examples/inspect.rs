//! Developer aid: where the features of a simulated trial went, link by link.
//! `cargo run --release -p articulate --example inspect -- OBJECT_OR_FAMILY SEED`

use articulate::pipeline::{self, PipelineParams};
use articulate_sim::{Body, Scene};
use articulate_track::GrayImage;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let object = args.get(1).map_or("scissors", |s| s.as_str());
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    // A paper object or a scene family (`articulate eval --families`).
    let mut spec = articulate::eval::scene_spec(object).expect("object or family");
    if std::env::var("CLEAN").is_ok() {
        spec.nuisances = articulate_sim::Nuisances::none();
    }
    if let Ok(off) = std::env::var("OFF") {
        for n in off.split(',') {
            match n {
                "lighting" => spec.nuisances.lighting_drift = false,
                "highlights" => spec.nuisances.highlights = false,
                "noise" => spec.nuisances.sensor_noise = false,
                "blur" => spec.nuisances.blur = false,
                "manipulator" => spec.nuisances.manipulator = false,
                "shadows" => spec.nuisances.shadows = false,
                _ => panic!("unknown nuisance {n}"),
            }
        }
    }
    let mut params = PipelineParams::default();
    if let Ok(w) = std::env::var("WINDOW") {
        params.track.window = w.parse().unwrap();
    }
    if let Ok(w) = std::env::var("TOL") {
        params.graph.tolerance_px = Some(w.parse().unwrap());
    }
    if let Ok(w) = std::env::var("NFEAT") {
        params.track.max_features = w.parse().unwrap();
    }
    if let Ok(w) = std::env::var("MINDIST") {
        params.track.min_distance = w.parse().unwrap();
    }
    if let Ok(w) = std::env::var("NCC") {
        params.track.min_correlation = w.parse().unwrap();
    }
    // REDETECT=N: new features every N frames where features were lost (the late tracks are
    // summarised per link below).
    if let Ok(every) = std::env::var("REDETECT") {
        params.track.redetect = true;
        params.track.redetect_every = every.parse().unwrap();
    }
    if std::env::var("NOREPEAT").is_ok() {
        params.track.reject_repeats = false;
    }
    let mut scene = Scene::new(&spec, seed).expect("scene");
    let frames = scene.explore().expect("explore");
    let truth = scene.truth();
    let out = pipeline::run(
        || Ok(frames.iter().map(|f| Ok(GrayImage::from_rgb8(f)))),
        "sim",
        spec.width,
        spec.height,
        &params,
        None,
    )
    .expect("pipeline");
    // What the truth shows at (x, y) in frame `k`.
    let on = |k: usize, x: f64, y: f64| match truth.body_at(k, x, y) {
        Body::Link(l) => format!("link{l}"),
        Body::Table => "table".into(),
        Body::Manipulator => "arm".into(),
    };
    let label = |p: [f32; 2]| on(0, p[0] as f64, p[1] as f64);
    let mut detected = std::collections::BTreeMap::new();
    for t in &out.tracks.tracks {
        if t.first_frame == 0 {
            let e = detected.entry(label(t.positions[0])).or_insert([0usize; 3]);
            e[0] += 1;
            if t.covers(0, out.tracks.frames - 1) {
                e[1] += 1;
            }
        }
    }
    // Late tracks (born after frame 0) that reach the last frame, by what they were born on:
    // how many, their birth frames, and how far their link turned from their birth to the end
    // relative to the table (what a body founded on them could show).
    let last = out.tracks.frames as usize - 1;
    let mut late: std::collections::BTreeMap<String, Vec<u32>> = Default::default();
    for t in &out.tracks.tracks {
        if t.first_frame > 0 && t.covers(t.first_frame, last as u32) {
            let p = t.positions[0];
            let at = on(t.first_frame as usize, p[0] as f64, p[1] as f64);
            late.entry(at).or_default().push(t.first_frame);
        }
    }
    for (at, births) in &late {
        let turn = at
            .strip_prefix("link")
            .and_then(|l| l.parse::<usize>().ok())
            .map(|l| {
                let poses = &truth.links[l].poses;
                let first = *births.iter().min().unwrap() as usize;
                (poses[last].theta - poses[first].theta).to_degrees()
            });
        println!(
            "late tracks to the end on {at}: {} born in frames {:?}; turn since the first {:?} deg",
            births.len(),
            births,
            turn
        );
    }
    let g = &out.joints.bodies.graph;
    if std::env::var("HCSDBG").is_ok() {
        let c = articulate_cluster::hcs(g.features.len() as u32, &g.edges, &params.hcs).unwrap();
        for (k, cl) in c.clusters.iter().enumerate() {
            let mut m: std::collections::BTreeMap<String, usize> = Default::default();
            for &v in cl {
                *m.entry(label(g.features[v as usize].positions[0]))
                    .or_insert(0) += 1;
            }
            println!("hcs cluster {k}: {m:?}");
        }
        if let Ok(want) = std::env::var("HCSSUB") {
            let want: Vec<&str> = want.split(',').collect();
            let vs: Vec<usize> = (0..g.features.len())
                .filter(|&v| want.contains(&label(g.features[v].positions[0]).as_str()))
                .collect();
            let mut index = vec![u32::MAX; g.features.len()];
            for (k, &v) in vs.iter().enumerate() {
                index[v] = k as u32;
            }
            let induced: Vec<[u32; 2]> = g
                .edges
                .iter()
                .filter_map(|e| {
                    let (a, b) = (index[e[0] as usize], index[e[1] as usize]);
                    (a != u32::MAX && b != u32::MAX).then_some([a.min(b), a.max(b)])
                })
                .collect();
            if let Ok(path) = std::env::var("HCSDUMP") {
                let mut txt = String::new();
                for (k, &v) in vs.iter().enumerate() {
                    txt += &format!(
                        "v {k} {} {}\n",
                        g.features[v].id,
                        label(g.features[v].positions[0])
                    );
                }
                for e in &induced {
                    txt += &format!("e {} {}\n", e[0], e[1]);
                }
                std::fs::write(path, txt).unwrap();
            }
            let c = articulate_cluster::hcs(vs.len() as u32, &induced, &params.hcs).unwrap();
            for (k, cl) in c.clusters.iter().enumerate() {
                let mut m: std::collections::BTreeMap<String, usize> = Default::default();
                for &v in cl {
                    *m.entry(label(g.features[vs[v as usize]].positions[0]))
                        .or_insert(0) += 1;
                }
                println!("sub cluster {k}: {m:?}");
            }
        }
    }
    for (k, b) in out.joints.bodies.bodies.iter().enumerate() {
        let mut c = std::collections::BTreeMap::new();
        for &v in &b.vertices {
            *c.entry(label(g.features[v as usize].positions[0]))
                .or_insert(0) += 1;
        }
        println!("body {k}: {c:?}");
        // FEATURE=id: that feature's every frame, tracked against the truth, and what covers
        // its true place (the arm, another link).
        if let Some(want) = std::env::var("FEATURE")
            .ok()
            .and_then(|s| s.parse::<u32>().ok())
        {
            for &v in &b.vertices {
                let f = &g.features[v as usize];
                if f.id != want {
                    continue;
                }
                let p0 = f.positions[0];
                for (i, q) in f.positions.iter().enumerate() {
                    let t = truth.track_point(0, [p0[0] as f64, p0[1] as f64], i);
                    let under = t.map(|t| on(i, t[0], t[1]));
                    println!(
                        "      frame {i}: tracked ({:.1},{:.1}) truth {:?} on {:?}",
                        q[0],
                        q[1],
                        t.map(|t| [(t[0] * 10.0).round() / 10.0, (t[1] * 10.0).round() / 10.0]),
                        under
                    );
                }
            }
        }
        let detail: usize = std::env::var("DETAIL")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(12);
        if b.vertices.len() < detail {
            for &v in &b.vertices {
                let f = &g.features[v as usize];
                let p0 = f.positions[0];
                let truth_end = truth
                    .track_point(0, [p0[0] as f64, p0[1] as f64], f.positions.len() - 1)
                    .map(|q| [q[0] - p0[0] as f64, q[1] - p0[1] as f64]);
                let steps: Vec<String> = f
                    .positions
                    .iter()
                    .step_by(6)
                    .map(|q| format!("({:.1},{:.1})", q[0] - p0[0], q[1] - p0[1]))
                    .collect();
                println!(
                    "    feature {} at {:?} [{}]: {}  truth end {:?}",
                    f.id,
                    p0,
                    label(p0),
                    steps.join(" "),
                    truth_end
                );
            }
        }
    }
    for &v in &out.joints.bodies.noise {
        detected
            .entry(label(g.features[v as usize].positions[0]))
            .or_insert([0; 3])[2] += 1;
    }
    println!("per label [detected, complete, noise]: {detected:?}");
    let mut bridged = std::collections::BTreeMap::new();
    for b in &g.bridged {
        if let Some(f) = g.features.iter().find(|f| f.id == b.id) {
            *bridged.entry(label(f.positions[0])).or_insert(0) += 1;
        }
    }
    println!("bridged per label: {bridged:?}");
    println!("tolerance {:?}", g.tolerance);
    {
        let labels: Vec<String> = g.features.iter().map(|f| label(f.positions[0])).collect();
        let mut deg: std::collections::BTreeMap<(String, String), usize> = Default::default();
        for e in &g.edges {
            let (a, b) = (&labels[e[0] as usize], &labels[e[1] as usize]);
            *deg.entry((a.clone(), b.clone())).or_insert(0) += 1;
            if a != b {
                *deg.entry((b.clone(), a.clone())).or_insert(0) += 1;
            }
        }
        let tol = g.tolerance.tolerance_px;
        let mut kinds: std::collections::BTreeMap<String, usize> = Default::default();
        for e in &g.edges {
            let (a, b) = (e[0] as usize, e[1] as usize);
            for (x, y) in [(a, b), (b, a)] {
                if labels[x] == "link0" && labels[y] == "table" {
                    let my = articulate_graph::Motion::of(&g.features[y].positions, tol);
                    let mx = articulate_graph::Motion::of(&g.features[x].positions, tol);
                    *kinds.entry(format!("{mx:?}-{my:?}")).or_insert(0) += 1;
                }
            }
        }
        println!("  link0-table edge motion classes: {kinds:?}");
        let travel: Vec<String> = (0..g.features.len())
            .filter(|&v| labels[v] == "link0")
            .map(|v| {
                let p = &g.features[v].positions;
                let p0 = p[0];
                format!(
                    "{:.0}",
                    p.iter()
                        .map(|q| (q[0] - p0[0]).hypot(q[1] - p0[1]))
                        .fold(0.0f32, f32::max)
                )
            })
            .collect();
        println!("  link0 travel: {}", travel.join(" "));
        let mut count: std::collections::BTreeMap<String, usize> = Default::default();
        for l in &labels {
            *count.entry(l.clone()).or_insert(0) += 1;
        }
        for ((a, b), n) in &deg {
            let per = if a == b { 2.0 * *n as f64 } else { *n as f64 } / count[a] as f64;
            println!("  mean degree {a} -> {b}: {per:.1}");
        }
    }
    // Features tracked well (end error under 0.6 px): how connected they are.
    {
        let last = g.frames as usize - 1;
        let err = |v: usize| {
            let f = &g.features[v];
            let p0 = f.positions[0];
            truth
                .track_point(0, [p0[0] as f64, p0[1] as f64], last)
                .map(|q| {
                    ((q[0] - f.positions[last][0] as f64).hypot(q[1] - f.positions[last][1] as f64))
                        as f32
                })
                .unwrap_or(f32::INFINITY)
        };
        let labels: Vec<String> = g.features.iter().map(|f| label(f.positions[0])).collect();
        for want in ["link0", "link1", "link2", "link3"] {
            let good: Vec<usize> = (0..g.features.len())
                .filter(|&v| labels[v] == want && err(v) < 0.6)
                .collect();
            let inside = g
                .edges
                .iter()
                .filter(|e| good.contains(&(e[0] as usize)) && good.contains(&(e[1] as usize)))
                .count();
            let mut out_edges: std::collections::BTreeMap<String, usize> = Default::default();
            for e in &g.edges {
                let (a, b) = (e[0] as usize, e[1] as usize);
                if good.contains(&a) && !good.contains(&b) {
                    *out_edges
                        .entry(format!(
                            "{}{}",
                            labels[b],
                            if err(b) < 0.6 { "+" } else { "-" }
                        ))
                        .or_insert(0) += 1;
                }
                if good.contains(&b) && !good.contains(&a) {
                    *out_edges
                        .entry(format!(
                            "{}{}",
                            labels[a],
                            if err(a) < 0.6 { "+" } else { "-" }
                        ))
                        .or_insert(0) += 1;
                }
            }
            let n = good.len();
            println!("good {want}: {n} features, {inside} of {} possible edges among them; edges out: {out_edges:?}", n * n.saturating_sub(1) / 2);
        }
    }
    for want in ["link0", "link1", "link2", "link3", "table"] {
        let vs: Vec<usize> = (0..g.features.len())
            .filter(|&v| label(g.features[v].positions[0]) == want)
            .collect();
        let mut r = Vec::new();
        for (i, &a) in vs.iter().enumerate() {
            for &b in &vs[i + 1..] {
                let (pa, pb) = (&g.features[a].positions, &g.features[b].positions);
                let d: Vec<f32> = pa
                    .iter()
                    .zip(pb)
                    .map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt())
                    .collect();
                r.push(
                    d.iter().cloned().fold(f32::MIN, f32::max)
                        - d.iter().cloned().fold(f32::MAX, f32::min),
                );
            }
        }
        let tol = g.tolerance.tolerance_px;
        let sub: Vec<[u32; 2]> = g
            .edges
            .iter()
            .filter_map(|e| {
                let (a, b) = (
                    vs.iter().position(|&v| v == e[0] as usize)?,
                    vs.iter().position(|&v| v == e[1] as usize)?,
                );
                Some([a as u32, b as u32])
            })
            .collect();
        let c = articulate_cluster::hcs(
            vs.len() as u32,
            &sub,
            &articulate_cluster::HcsParams::default(),
        )
        .unwrap();
        if want != "table" {
            println!(
                "{want}: {} vertices, {} internal edges at tol {tol:.2}; HCS alone: {:?}",
                vs.len(),
                sub.len(),
                c.clusters.iter().map(|c| c.len()).collect::<Vec<_>>()
            );
        }
        r.sort_by(|a, b| a.total_cmp(b));
        if !r.is_empty() {
            println!(
                "{want}: {} pairs, range quantiles 10/50/90/max: {:.2} {:.2} {:.2} {:.2}",
                r.len(),
                r[r.len() / 10],
                r[r.len() / 2],
                r[r.len() * 9 / 10],
                r[r.len() - 1]
            );
        }
    }
    let last = (out.tracks.frames - 1) as usize;
    for t in &out.tracks.tracks {
        if t.first_frame != 0 {
            continue;
        }
        let p0 = t.positions[0];
        if let Body::Link(l) = truth.body_at(0, p0[0] as f64, p0[1] as f64) {
            // Fraction of the 21x21 window on the same link.
            let mut on = 0;
            for dy in -10..=10 {
                for dx in -10..=10 {
                    if truth.link_at(0, p0[0] as f64 + dx as f64, p0[1] as f64 + dy as f64)
                        == Some(l)
                    {
                        on += 1;
                    }
                }
            }
            let end = t.positions.len() - 1;
            let want = truth
                .link_point_in_frame(l, [p0[0] as f64, p0[1] as f64], end)
                .unwrap();
            let got = t.positions[end];
            if std::env::var("PERFRAME").is_ok_and(|v| v.parse::<usize>().ok() == Some(l))
                && t.end.is_none()
            {
                let errs: Vec<String> = (0..t.positions.len())
                    .step_by(5)
                    .map(|k| {
                        let w = truth
                            .link_point_in_frame(l, [p0[0] as f64, p0[1] as f64], k)
                            .unwrap();
                        let g = t.positions[k];
                        format!(
                            "{:+.1},{:+.1}[{:+.0},{:+.0}]",
                            g[0] as f64 - w[0],
                            g[1] as f64 - w[1],
                            w[0] - p0[0] as f64,
                            w[1] - p0[1] as f64
                        )
                    })
                    .collect();
                println!(
                    "  per-frame error (every 5th) of {}: {}",
                    t.id,
                    errs.join(" ")
                );
            }
            println!("link{l} feature {:>3} at ({:.0},{:.0}): window on link {:>3.0}%  tracked to frame {end:>2}{}  error {:.2} px", t.id, p0[0], p0[1], 100.0 * on as f64 / 441.0,
                t.end.map_or(String::new(), |e| format!(" ({:?})", e.1)), ((got[0] as f64 - want[0]).powi(2) + (got[1] as f64 - want[1]).powi(2)).sqrt());
        }
    }
    let _ = last;
    for j in &truth.joints {
        println!(
            "true joint {} {:?} values {:.3} .. {:.3}",
            j.name,
            j.kind,
            j.values[0],
            j.values[j.values.len() - 1]
        );
    }
    for l in &truth.links {
        let (a, b) = (l.poses[0], l.poses[l.poses.len() - 1]);
        println!("link {} moves {:?} -> {:?}", l.name, a, b);
    }
    for p in &out.joints.pairs {
        println!(
            "pair {:?}: {:?} conf {:.3} motion {:.2}px rot {:.3} sigma {:.3} rms rigid/rev/pri/free {:.3}/{:.3}/{:.3}/{:.3} bic rev-pri {:.1} prior {:.1}",
            p.bodies, p.relation, p.confidence, p.relative_motion_px, p.relative_rotation_rad,
            p.noise_px, p.rms_px.rigid, p.rms_px.revolute, p.rms_px.prismatic, p.rms_px.free,
            p.bic.revolute - p.bic.prismatic, p.revolute.prior_penalty
        );
    }
}
