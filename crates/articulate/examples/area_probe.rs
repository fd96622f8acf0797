//! Developer aid: what the 90° task's link areas hold at the end, by the simulator's truth.
//! `cargo run --release -p articulate --example area_probe -- OBJECT SEED..`
//!
//! For each seed: the task is run as `articulate eval --task` runs it; then the two links' areas
//! are measured once more on the last frame (one measurement, not the loop's memory of several)
//! and every area pixel is classified by what the truth shows there: its own link, the other
//! link, the table (split by the side of the link it lies on, along the simulator's shadow
//! offset), the arm. The angle is given on the whole areas, on the own-link pixels only, on the
//! links' truly visible pixels, and by the truth. `AREA_PROBE_PNG=DIR` also draws them.
//! The loop's cells off their link are split by their distance from it: the rim along the
//! outline (within 3 px) and the far ones, with the angle left by each. `NOLIGHT=1` turns the
//! simulator's lighting drift (gain, gradient, vignetting) off and `NOHIGHLIGHT=1` its highlights
//! fixed in the image, to see what the light does to a trial. Each link's fitted motion (the
//! one the areas are found with) is compared with the truth's over its visible pixels.
//!
//! The one measurement is not the loop's: the loop keeps the cells found in two measurements or
//! more since the first frame, and where the links end near their first-frame pose one
//! measurement finds little (scissors 88). The loop's own last areas
//! ([`task::TaskOutcome::link_shapes`]) are classified too, each by the link under most of its
//! cells (`-loop.png`).

use articulate::pipeline::PipelineParams;
use articulate::task::{self, AreaMemory, Bodies, TaskParams};
use articulate_sim::{Body, Scene};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let object = args.get(1).map_or("scissors", |s| s.as_str());
    let seeds: Vec<u64> = args[2.min(args.len())..]
        .iter()
        .filter_map(|s| s.parse().ok())
        .collect();
    for seed in seeds {
        probe(object, seed);
    }
}

fn probe(object: &str, seed: u64) {
    let mut spec = articulate::eval::scene_spec(object).expect("object");
    if std::env::var("NOLIGHT").is_ok() {
        spec.nuisances.lighting_drift = false;
    }
    if std::env::var("NOHIGHLIGHT").is_ok() {
        spec.nuisances.highlights = false;
    }
    let mut scene = Scene::new(&spec, seed).expect("scene");
    let frames = scene.explore().expect("explore");
    let out = articulate::eval::learn_frames(&frames, "sim", &spec, &PipelineParams::default())
        .expect("pipeline");
    let params = TaskParams::default();
    let Ok(outcome) = task::reach(
        &mut scene,
        &frames[0],
        &out.joints,
        &out.model,
        task::Target::Angle(90f64.to_radians()),
        &params,
    ) else {
        println!("{object} {seed}: the task did not run");
        return;
    };
    let Some((id, _, _)) = task::choose_joint(&out.model) else {
        return;
    };
    let bodies = Bodies {
        first: Bodies::learned(&out.joints, &out.model).first,
        now: outcome.bodies_now.clone(),
    };
    let state = task::joint_state_in(&out.model, &bodies, id).expect("state");
    let last = outcome.frames.last().expect("frames");
    let shapes = task::link_shapes(
        &frames[0],
        last,
        &state,
        params.area.as_ref(),
        &mut AreaMemory::default(),
    );
    let truth = scene.truth();
    let k = truth.frame_count - 1;
    // The links under the two bodies' features now: the most frequent per body.
    let link_of = |pts: &[[f64; 2]]| {
        let mut n = std::collections::BTreeMap::new();
        for p in pts {
            if let Body::Link(l) = truth.body_at(k, p[0], p[1]) {
                *n.entry(l).or_insert(0) += 1;
            }
        }
        n.into_iter().max_by_key(|&(_, c)| c).map(|(l, _)| l)
    };
    let (Some(la), Some(lb)) = (link_of(&state.root_points), link_of(&state.pushed_points)) else {
        return;
    };
    let shadow = spec.render.object_shadow_offset_px;
    let classify = |pts: &[[f64; 2]], own: usize, other: usize| {
        // own, other link, table on the shadow side, table elsewhere, arm
        let mut c = [0usize; 5];
        let mut own_pts = Vec::new();
        for &q in pts {
            match truth.body_at(k, q[0], q[1]) {
                Body::Link(l) if l == own => {
                    c[0] += 1;
                    own_pts.push(q);
                }
                Body::Link(l) if l == other => c[1] += 1,
                Body::Link(_) => c[1] += 1,
                Body::Table => {
                    // On the shadow's side: the point the shadow offset came from is on the link.
                    let from = [q[0] - shadow[0], q[1] - shadow[1]];
                    if truth.body_at(k, from[0], from[1]) == Body::Link(own) {
                        c[2] += 1
                    } else {
                        c[3] += 1
                    }
                }
                Body::Manipulator => c[4] += 1,
            }
        }
        (c, own_pts)
    };
    let (ca, own_a) = classify(&shapes.root, la, lb);
    let (cb, own_b) = classify(&shapes.pushed, lb, la);
    let angle = |a: &[[f64; 2]], b: &[[f64; 2]]| {
        articulate_plan::link_angle(a, b, state.pivot)
            .map(f64::to_degrees)
            .unwrap_or(f64::NAN)
    };
    let true_now = truth
        .joints
        .iter()
        .position(|j| [j.parent, j.child] == [la, lb] || [j.parent, j.child] == [lb, la])
        .and_then(|j| task::true_angle(&truth, j, k))
        .map(f64::to_degrees);
    // The links' truly visible pixels now (what a perfect area test would find, uncovered or
    // not).
    let visible = |link: usize| {
        let mut v = Vec::new();
        for y in 0..truth.height {
            for x in 0..truth.width {
                if truth.body_at(k, x as f64, y as f64) == Body::Link(link) {
                    v.push([x as f64, y as f64]);
                }
            }
        }
        v
    };
    let (va, vb) = (visible(la), visible(lb));
    // How far the motions the areas are found with (fitted to the bodies' features, first frame
    // to now) put each link's visible pixels from where the truth's motion puts them, in the
    // first frame: a motion a fraction of a pixel off spoils the match of a textured part.
    for (name, link, first_pts, now_pts, vis) in [
        (
            "root",
            la,
            &state.root_points_first,
            &state.root_points,
            &va,
        ),
        (
            "pushed",
            lb,
            &state.pushed_points_first,
            &state.pushed_points,
            &vb,
        ),
    ] {
        let (Some(fit), Some(p0), Some(pk)) = (
            task::robust_rigid_fit(first_pts, now_pts),
            truth.links[link].poses.first(),
            truth.links[link].poses.get(k),
        ) else {
            continue;
        };
        let now_from_first = pk.compose(&p0.inverse());
        let back_true = now_from_first.inverse();
        let back_fit = fit.inverse();
        let mut err: Vec<f64> = vis
            .iter()
            .map(|q| {
                let (a, b) = (back_true.apply(*q), back_fit.apply(*q));
                (a[0] - b[0]).hypot(a[1] - b[1])
            })
            .collect();
        err.sort_by(|a, b| a.total_cmp(b));
        if let (Some(m), Some(x)) = (err.get(err.len() / 2), err.last()) {
            println!("  {name} link's fitted motion against the truth's, over its visible pixels: median {m:.2} px, most {x:.2} px");
        }
    }
    let far = |pts: &[[f64; 2]]| {
        pts.iter()
            .map(|q| (q[0] - state.pivot[0]).hypot(q[1] - state.pivot[1]))
            .fold(0.0f64, f64::max)
    };
    let reach = far(&state.root_points).max(far(&state.pushed_points));
    println!(
        "  searched within {:.1} px of the pivot (features to {reach:.1}); the links reach {:.1} and {:.1}",
        params.area.as_ref().map_or(0.0, |a| a.reach_factor) * reach,
        far(&va),
        far(&vb)
    );
    // AREA_PROBE_PNG=DIR: the last frame, dimmed, with each link's found cells (own link green,
    // elsewhere blue) and its visible pixels no cell covers (red).
    // Per link: its cells, its link by the truth, and its visible pixels (to mark those missed).
    type Drawn<'a> = (&'a [[f64; 2]], usize, Option<&'a [[f64; 2]]>);
    let picture = |name: &str, links: [Drawn; 2]| {
        let Ok(dir) = std::env::var("AREA_PROBE_PNG") else {
            return;
        };
        let mut img = last.clone();
        for p in img.pixels_mut() {
            p.0 = p.0.map(|v| v / 2);
        }
        let half = task::AREA_CELL_PX / 2.0;
        let covered = |cells: &[[f64; 2]], q: [f64; 2]| {
            cells
                .iter()
                .any(|c| (c[0] - q[0]).abs() <= half && (c[1] - q[1]).abs() <= half)
        };
        for (cells, own, visible) in links {
            for q in visible
                .unwrap_or(&[])
                .iter()
                .filter(|q| !covered(cells, **q))
            {
                img.put_pixel(q[0] as u32, q[1] as u32, image::Rgb([255, 0, 0]));
            }
            for c in cells {
                let on = truth.body_at(k, c[0], c[1]) == Body::Link(own);
                let colour = if on { [0, 220, 0] } else { [40, 120, 255] };
                img.put_pixel(c[0] as u32, c[1] as u32, image::Rgb(colour));
            }
        }
        let path = format!("{dir}/{object}-{seed}{name}.png");
        img.save(&path).expect("write the picture");
        println!("  wrote {path}");
    };
    picture(
        "",
        [
            (&shapes.root, la, Some(&va)),
            (&shapes.pushed, lb, Some(&vb)),
        ],
    );
    println!(
        "  visible pixels: root {} (found {:.0} %), pushed {} (found {:.0} %); angle on them {:.2}",
        va.len(),
        100.0 * own_a.len() as f64 / va.len().max(1) as f64,
        vb.len(),
        100.0 * own_b.len() as f64 / vb.len().max(1) as f64,
        angle(&va, &vb)
    );
    // The loop's own last areas (its memory of several measurements), each link by the truth
    // under most of its cells.
    let [loop_a, loop_b] = &outcome.link_shapes;
    if let (Some(a), Some(b)) = (link_of(loop_a), link_of(loop_b)) {
        let (la_c, own_la) = classify(loop_a, a, b);
        let (lb_c, own_lb) = classify(loop_b, b, a);
        println!(
            "  the loop's areas: all {:.2}, own-link only {:.2}; cells: link {a} {la_c:?}, link {b} {lb_c:?}",
            angle(loop_a, loop_b),
            angle(&own_la, &own_lb),
        );
        picture("-loop", [(loop_a, a, None), (loop_b, b, None)]);
        // What the cells off their link do: the angle without those more than 3 px from it (the
        // far ones: blobs of the board), and without those within 3 px (the rim along the
        // outline).
        let near_own = |q: &[f64; 2], own: usize| {
            (-3..=3).any(|dy| {
                (-3..=3).any(|dx| {
                    truth.body_at(k, q[0] + dx as f64, q[1] + dy as f64) == Body::Link(own)
                })
            })
        };
        let split = |cells: &[[f64; 2]], own: usize| {
            let (mut no_far, mut no_rim) = (Vec::new(), Vec::new());
            for &q in cells {
                let on = truth.body_at(k, q[0], q[1]) == Body::Link(own);
                let near = near_own(&q, own);
                if on || near {
                    no_far.push(q);
                }
                if on || !near {
                    no_rim.push(q);
                }
            }
            (no_far, no_rim)
        };
        let ((fa, ra), (fb, rb)) = (split(loop_a, a), split(loop_b, b));
        println!(
            "  the loop's areas without the cells more than 3 px off their link: {:.2} ({} and {} cells left out); without those within 3 px: {:.2}",
            angle(&fa, &fb),
            loop_a.len() - fa.len(),
            loop_b.len() - fb.len(),
            angle(&ra, &rb)
        );
    }
    println!(
        "{object} {seed}: end true {:?} measured {:.2}; again: all {:.2}, own-link only {:.2}, truth {:?}; \
         cells [own, other link, table shadow side, table other, arm]: root {:?}, pushed {:?}",
        outcome.true_value,
        outcome.measured,
        angle(&shapes.root, &shapes.pushed),
        angle(&own_a, &own_b),
        true_now,
        ca,
        cb
    );
}
