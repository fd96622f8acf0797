//! Models of synthetic objects: structure, roots, DH rows, file formats.

use articulate_joints::synth::{body_set, grid, Pose, SynthBody};
use articulate_joints::{find_joints, Joint, JointKind, JointParams, JointSet};
use articulate_model::{build_model, to_dot, to_urdf, Model, ModelError, ModelParams};
use std::f64::consts::FRAC_PI_2;

fn progress(t: usize, frames: usize) -> f64 {
    t as f64 / (frames.max(2) - 1) as f64
}

/// A push of the whole object: a drift with an accelerating turn about `centre` (a generic
/// motion, so that no link looks hinged to the table).
fn push(centre: [f64; 2], t: usize, frames: usize) -> Pose {
    let s = progress(t, frames);
    Pose::rotation_about(centre, 0.2 * s * s).then(&Pose::translation([
        30.0 * s,
        15.0 * (std::f64::consts::PI * s).sin(),
    ]))
}

/// Background + scissors (pushed; blade 2 opens about (300, 200) relative to blade 1).
fn scissors() -> JointSet {
    let frames = 25;
    let bg = SynthBody::new(
        grid(20.0, 20.0, 15, 12, 40.0)
            .into_iter()
            .filter(|p| !(150.0..250.0).contains(&p[1]))
            .collect(),
        vec![Pose::IDENTITY; frames],
    );
    let c = [250.0, 200.0];
    let a = SynthBody::new(
        grid(210.0, 188.0, 10, 4, 8.0),
        (0..frames).map(|t| push(c, t, frames)).collect(),
    );
    let b = SynthBody::new(
        grid(310.0, 188.0, 10, 4, 8.0),
        (0..frames)
            .map(|t| {
                Pose::rotation_about([300.0, 200.0], 0.6 * progress(t, frames))
                    .then(&push(c, t, frames))
            })
            .collect(),
    );
    find_joints(
        body_set(640, 480, &[bg, a, b], 0.3, 1),
        &JointParams::default(),
    )
    .expect("joints")
}

/// Background, base, arm (revolute on base), forearm (revolute on arm), slider (prismatic on base).
fn toy() -> JointSet {
    let frames = 40;
    let bg = SynthBody::new(
        grid(10.0, 10.0, 16, 4, 40.0)
            .into_iter()
            .filter(|p| p[1] < 150.0)
            .collect(),
        vec![Pose::IDENTITY; frames],
    );
    let push = |t: usize| push([152.0, 312.0], t, frames);
    let base = SynthBody::new(
        grid(100.0, 300.0, 14, 4, 8.0),
        (0..frames).map(push).collect(),
    );
    let p1 = [210.0, 290.0];
    let arm_motion =
        move |t: usize| Pose::rotation_about(p1, 0.4 * progress(t, frames)).then(&push(t));
    let arm = SynthBody::new(
        grid(200.0, 200.0, 3, 10, 8.0),
        (0..frames).map(arm_motion).collect(),
    );
    let p2 = [210.0, 190.0];
    let fore = SynthBody::new(
        grid(220.0, 180.0, 10, 3, 8.0),
        (0..frames)
            .map(|t| {
                Pose::rotation_about(p2, -0.7 * progress(t, frames).powi(2)).then(&arm_motion(t))
            })
            .collect(),
    );
    let slider = SynthBody::new(
        grid(120.0, 340.0, 6, 3, 8.0),
        (0..frames)
            .map(|t| Pose::translation([50.0 * progress(t, frames).powi(2), 0.0]).then(&push(t)))
            .collect(),
    );
    find_joints(
        body_set(640, 480, &[bg, base, arm, fore, slider], 0.4, 2),
        &JointParams::default(),
    )
    .expect("joints")
}

#[test]
fn one_joint_object() {
    let js = scissors();
    let m = build_model(&js, &ModelParams::default());
    m.validate().expect("valid");
    assert_eq!(m.background, Some(0));
    assert_eq!(m.objects.len(), 2);
    assert_eq!(m.objects[0].bodies, vec![0]);
    assert!(
        m.objects[0].background && m.objects[0].structure == "single" && m.objects[0].dh.is_empty()
    );
    let o = &m.objects[1];
    assert_eq!(o.bodies, vec![1, 2]);
    assert_eq!(
        o.root,
        Some(1),
        "the blade that moved least relative to the background is the root"
    );
    assert_eq!(o.structure, "serial");
    assert_eq!(m.joints.len(), 1);
    let j = &m.joints[0];
    assert_eq!(
        (j.kind, j.bodies, j.parent, j.child, j.in_tree),
        (JointKind::Revolute, [1, 2], 1, 2, true)
    );
    assert!((j.position[0] - 300.0).abs() < 1.0 && (j.position[1] - 200.0).abs() < 1.0);
    assert!(j.axis.is_none());
    assert!(
        j.lower.abs() < 0.02 && (j.upper - 0.6).abs() < 0.02,
        "{} {}",
        j.lower,
        j.upper
    );
    // DH: z0 at the pivot, tool axis at blade 2's centroid (346, 200): a = 46, θ = 0, d = α = 0.
    assert_eq!(o.dh.len(), 1);
    let r = &o.dh[0];
    assert_eq!(r.variable, "theta");
    assert!((r.a - 46.0).abs() < 1.0, "a = {}", r.a);
    assert!(
        r.theta.abs() < 0.03 && r.d.abs() < 1e-9 && r.alpha.abs() < 1e-9,
        "{r:?}"
    );
    assert!((r.upper - r.lower - 0.6).abs() < 0.03);
    assert_eq!(o.chains.len(), 1);
    assert_eq!(o.chains[0].bodies, vec![1, 2]);
    for b in &m.bodies {
        assert_eq!(b.points.len() as u32, b.features);
    }
    assert_eq!(m.relations.len(), 3);
}

#[test]
fn branching_toy() {
    let js = toy();
    let m = build_model(&js, &ModelParams::default());
    m.validate().expect("valid");
    assert_eq!(m.objects.len(), 2, "{:#?}", m.relations);
    let o = &m.objects[1];
    assert_eq!(o.bodies, vec![1, 2, 3, 4]);
    assert_eq!(
        o.root,
        Some(1),
        "the base moved least relative to the background"
    );
    let moved = |b: u32| {
        m.relations
            .iter()
            .find(|r| r.bodies == [0, b])
            .expect("relation")
            .relative_motion_px
    };
    assert!([2, 3, 4].iter().all(|&b| moved(b) > moved(1)));
    assert_eq!(o.structure, "branching");
    assert!(o.loop_joints.is_empty());
    assert_eq!(o.joints.len(), 3);
    assert_eq!(o.chains.len(), 2);
    let by_child = |c: u32| m.joints.iter().find(|j| j.child == c).expect("joint");
    assert_eq!(by_child(2).parent, 1);
    assert_eq!(by_child(3).parent, 2);
    assert_eq!(by_child(4).parent, 1);
    assert_eq!(by_child(4).kind, JointKind::Prismatic);
    // Chain base → arm → forearm: the arm's row has a = |p2 − p1| = 100, α = 0.
    let chain = o
        .chains
        .iter()
        .find(|c| c.bodies == vec![1, 2, 3])
        .expect("arm chain");
    assert!((chain.dh[0].a - 100.0).abs() < 1.5, "{:?}", chain.dh[0]);
    assert!(chain.dh[0].alpha.abs() < 1e-9 && chain.dh[0].d.abs() < 1e-9);
    // Chain base → slider: a prismatic row; the tool axis (+z) is perpendicular: α = ±π/2.
    let chain = o
        .chains
        .iter()
        .find(|c| c.bodies == vec![1, 4])
        .expect("slider chain");
    assert_eq!(chain.dh[0].variable, "d");
    assert!(
        (chain.dh[0].alpha.abs() - FRAC_PI_2).abs() < 1e-9,
        "{:?}",
        chain.dh[0]
    );
    // The prismatic axis is along the slide (image x, rotated by the push at frame 0 = none).
    let ax = by_child(4).axis.expect("axis");
    assert!(ax[0] > 0.999, "{ax:?}");
    assert_eq!(o.dh.len(), 3);
}

/// A hand-made 3-joint serial chain (revolute, revolute, prismatic), to check DH exactly.
fn hand_chain() -> JointSet {
    let frames = 3;
    let bodies: Vec<SynthBody> = [
        [100.0, 100.0],
        [200.0, 100.0],
        [300.0, 100.0],
        [300.0, 200.0],
    ]
    .iter()
    .map(|&c| {
        SynthBody::new(
            grid(c[0] - 8.0, c[1] - 8.0, 3, 3, 8.0),
            vec![Pose::IDENTITY; frames],
        )
    })
    .collect();
    let mut js =
        find_joints(body_set(640, 480, &bodies, 0.1, 3), &JointParams::default()).expect("joints");
    let joint = |id: u32, kind, bodies, position, axis| Joint {
        id,
        kind,
        bodies,
        position,
        axis,
        confidence: 0.9,
        range: 0.5,
        lower: 0.0,
        upper: 0.5,
        residual_px: 0.1,
        support_features: 0,
        values: vec![0.0; frames],
    };
    js.joints = vec![
        joint(0, JointKind::Revolute, [0, 1], [150.0, 100.0], None),
        joint(1, JointKind::Revolute, [1, 2], [250.0, 100.0], None),
        // Stored as [reference = 3, moving = 2]: the model must flip it to parent 2 → child 3.
        joint(
            2,
            JointKind::Prismatic,
            [3, 2],
            [300.0, 150.0],
            Some([0.0, 1.0]),
        ),
    ];
    js
}

#[test]
fn serial_three_joint_chain() {
    let js = hand_chain();
    let m = build_model(
        &js,
        &ModelParams {
            background: Some(0),
            min_confidence: 0.5,
            ..ModelParams::default()
        },
    );
    m.validate().expect("valid");
    assert_eq!(m.objects.len(), 1);
    let o = &m.objects[0];
    assert_eq!((o.root, o.structure.as_str()), (Some(0), "serial"));
    assert_eq!(o.dh.len(), 3);
    let j2 = m.joint(2).expect("j2");
    assert_eq!((j2.parent, j2.child), (2, 3));
    assert_eq!(
        j2.axis,
        Some([-0.0, -1.0]),
        "flipped so the child moves toward +axis"
    );
    let r = &o.dh;
    // Revolute (150,100) → revolute (250,100): a = 100, θ = 0 (x0 = image x), α = d = 0.
    assert!((r[0].a - 100.0).abs() < 1e-9 && r[0].theta.abs() < 1e-12 && r[0].alpha.abs() < 1e-12);
    // Revolute (250,100) → prismatic through (300,150) along −y: the line x = 300 is 50 px away.
    assert!(
        (r[1].a - 50.0).abs() < 1e-9 && (r[1].alpha.abs() - FRAC_PI_2).abs() < 1e-12,
        "{:?}",
        r[1]
    );
    assert_eq!(r[2].variable, "d");
    // Prismatic → tool axis at body 3's centroid (300, 200), on the prismatic line: they meet.
    // (The tool axis is at the measured centroid, 0.1 px noise.)
    assert!(
        r[2].a.abs() < 0.2 && (r[2].alpha.abs() - FRAC_PI_2).abs() < 1e-12,
        "{:?}",
        r[2]
    );
    // d of the prismatic row: from the frame-1 origin on the line (300, 100) to (300, 200) along −y.
    assert!((r[2].d + 100.0).abs() < 0.2, "{:?}", r[2]);
    // Confidence filter.
    let none = build_model(
        &js,
        &ModelParams {
            background: Some(0),
            min_confidence: 0.95,
            ..ModelParams::default()
        },
    );
    assert_eq!(none.objects.len(), 4);
    assert!(none.joints.is_empty());
}

#[test]
fn a_root_the_user_names_starts_the_chains() {
    // The hand chain hangs from the background (body 0). Named root 3, the far end: the tree is
    // grown from it, every joint's parent is now on its side, and the one chain runs 3 -> 0.
    let js = hand_chain();
    let default = build_model(&js, &ModelParams::default());
    let named = build_model(
        &js,
        &ModelParams {
            roots: vec![3],
            ..ModelParams::default()
        },
    );
    named.validate().expect("valid");
    assert_eq!(default.objects[0].root, Some(0));
    let o = &named.objects[0];
    assert_eq!(o.root, Some(3));
    assert_eq!(o.chains.len(), 1);
    assert_eq!(o.chains[0].bodies, vec![3, 2, 1, 0]);
    assert_eq!(o.dh.len(), default.objects[0].dh.len());
    for j in &named.joints {
        let d = default.joint(j.id).expect("same joints");
        assert_eq!((j.parent, j.child), (d.child, d.parent), "joint {}", j.id);
    }
    // Ids that name no body are reported for the caller to refuse.
    let p = ModelParams {
        roots: vec![3, 42],
        ..ModelParams::default()
    };
    assert_eq!(p.unknown_roots(&js), vec![42]);
}

#[test]
fn loop_joint_is_kept_out_of_the_tree() {
    let mut js = hand_chain();
    let mut extra = js.joints[0].clone();
    extra.id = 3;
    extra.bodies = [0, 2];
    extra.confidence = 0.6;
    js.joints.push(extra);
    let m = build_model(&js, &ModelParams::default());
    m.validate().expect("valid");
    let o = &m.objects[0];
    assert_eq!(o.loop_joints, vec![3]);
    assert!(!m.joint(3).expect("j3").in_tree);
    assert_eq!(o.dh.len(), 3);
    assert!(to_urdf(&m, 0.001, "loop").contains("loop-closing"));
    assert!(to_dot(&m).contains("style=dashed"));
}

#[test]
fn json_round_trip_and_contract_names() {
    let m = build_model(&scissors(), &ModelParams::default());
    let text = m.to_json_pretty();
    let back = Model::from_json(&text).expect("parse");
    assert_eq!(back, m);
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    for k in [
        "format", "version", "image", "frames", "bodies", "joints", "objects",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    assert_eq!(v["format"], "articulate-model");
    assert_eq!(v["version"], 1);
    assert_eq!(v["image"]["width"], 640);
    assert_eq!(v["image"]["height"], 480);
    for k in ["id", "object", "points"] {
        assert!(v["bodies"][0].get(k).is_some(), "body misses {k}");
    }
    assert!(v["bodies"][0]["points"][0]
        .as_array()
        .is_some_and(|p| p.len() == 2));
    let j = &v["joints"][0];
    for k in ["id", "kind", "bodies", "position", "axis", "confidence"] {
        assert!(j.get(k).is_some(), "joint misses {k}");
    }
    assert_eq!(j["kind"], "revolute");
    assert!(j["axis"].is_null());
    let o = &v["objects"][1];
    for k in ["id", "bodies", "joints", "dh"] {
        assert!(o.get(k).is_some(), "object misses {k}");
    }
    for k in ["joint", "theta", "d", "a", "alpha"] {
        assert!(o["dh"][0].get(k).is_some(), "dh misses {k}");
    }
    assert!(v["relations"]
        .as_array()
        .is_some_and(|r| r.iter().any(|x| x["relation"] == "disconnected")));
}

#[test]
fn minimal_contract_json_is_read() {
    let text = r#"{"format":"articulate-model","version":1,"image":{"width":640,"height":480},"frames":10,
      "bodies":[{"id":0,"object":0,"points":[[1,2],[3,4]]},{"id":1,"object":0,"points":[[5,6]]}],
      "joints":[{"id":0,"kind":"prismatic","bodies":[0,1],"position":[3,4],"axis":[1,0],"confidence":0.9,"extra":"ok"}],
      "objects":[{"id":0,"bodies":[0,1],"joints":[0],"dh":[{"joint":0,"theta":0.0,"d":0.0,"a":0.0,"alpha":1.5707963}]}]}"#;
    let m = Model::from_json(text).expect("minimal model");
    assert_eq!(m.joints[0].kind, JointKind::Prismatic);
}

#[test]
fn bad_json_is_refused() {
    let good = build_model(&scissors(), &ModelParams::default()).to_json_pretty();
    let e =
        Model::from_json(&good.replace("\"articulate-model\"", "\"something-else\"")).unwrap_err();
    assert!(matches!(e, ModelError::Format(_)), "{e}");
    let e = Model::from_json(&good.replacen("\"version\": 1", "\"version\": 2", 1)).unwrap_err();
    assert!(matches!(e, ModelError::Version(2)), "{e}");
    let e = Model::from_json("{ not json").unwrap_err();
    assert!(matches!(e, ModelError::Json(_)), "{e}");
    let mut v: serde_json::Value = serde_json::from_str(&good).expect("json");
    v["joints"][0]["bodies"][1] = serde_json::json!(77);
    let e = Model::from_json(&v.to_string()).unwrap_err();
    assert!(
        matches!(e, ModelError::Invalid(_)) && e.to_string().contains("77"),
        "{e}"
    );
    let mut v: serde_json::Value = serde_json::from_str(&good).expect("json");
    v["bodies"][0]["object"] = serde_json::json!(9);
    assert!(matches!(
        Model::from_json(&v.to_string()),
        Err(ModelError::Invalid(_))
    ));
    let mut v: serde_json::Value = serde_json::from_str(&good).expect("json");
    v["objects"][1]["dh"][0]["joint"] = serde_json::json!(5);
    assert!(matches!(
        Model::from_json(&v.to_string()),
        Err(ModelError::Invalid(_))
    ));
    let mut v: serde_json::Value = serde_json::from_str(&good).expect("json");
    v["joints"][0]["confidence"] = serde_json::json!(1.5);
    assert!(matches!(
        Model::from_json(&v.to_string()),
        Err(ModelError::Invalid(_))
    ));
    // A number too large for f64 is refused (by the parser or as non-finite).
    let huge = good.replacen("\"confidence\": ", "\"confidence\": 1e999, \"x\": ", 1);
    assert!(Model::from_json(&huge).is_err());
}

/// A minimal XML well-formedness check: balanced, properly nested elements, quoted attributes,
/// one root; returns (element name, attributes) in document order.
type Element = (String, Vec<(String, String)>);

fn parse_xml(s: &str) -> Result<Vec<Element>, String> {
    let mut out = Vec::new();
    let mut stack: Vec<String> = Vec::new();
    let mut rest = s.trim_start();
    if let Some(r) = rest.strip_prefix("<?xml") {
        rest = &r[r.find("?>").ok_or("unterminated declaration")? + 2..];
    }
    let mut roots = 0;
    while let Some(lt) = rest.find('<') {
        if !rest[..lt].trim().is_empty() && stack.is_empty() {
            return Err("text outside the root".into());
        }
        rest = &rest[lt..];
        if let Some(r) = rest.strip_prefix("<!--") {
            let end = r.find("-->").ok_or("unterminated comment")?;
            if r[..end].contains("--") {
                return Err("-- inside a comment".into());
            }
            rest = &r[end + 3..];
            continue;
        }
        let gt = rest.find('>').ok_or("unterminated tag")?;
        let tag = &rest[1..gt];
        rest = &rest[gt + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            let open = stack.pop().ok_or("close without open")?;
            if open != name.trim() {
                return Err(format!("</{name}> closes <{open}>"));
            }
            continue;
        }
        let self_closing = tag.ends_with('/');
        let body = tag.trim_end_matches('/');
        let mut parts = body.splitn(2, char::is_whitespace);
        let name = parts.next().unwrap_or("").to_string();
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_alphanumeric() || c == '_' || c == '-')
        {
            return Err(format!("bad element name {name:?}"));
        }
        let mut attrs = Vec::new();
        let mut a = parts.next().unwrap_or("").trim();
        while !a.is_empty() {
            let eq = a
                .find('=')
                .ok_or(format!("attribute without value in <{name}>"))?;
            let key = a[..eq].trim().to_string();
            let v = a[eq + 1..].trim_start();
            let v = v
                .strip_prefix('"')
                .ok_or(format!("unquoted attribute {key}"))?;
            let end = v.find('"').ok_or("unterminated attribute")?;
            if v[..end].contains('<') || v[..end].contains('&') && !v[..end].contains(';') {
                return Err("bad character in attribute".into());
            }
            if attrs.iter().any(|(k, _): &(String, String)| *k == key) {
                return Err(format!("duplicate attribute {key}"));
            }
            attrs.push((key, v[..end].to_string()));
            a = v[end + 1..].trim_start();
        }
        if stack.is_empty() {
            roots += 1;
        }
        out.push((name.clone(), attrs));
        if !self_closing {
            stack.push(name);
        }
    }
    if !stack.is_empty() {
        return Err(format!("unclosed {stack:?}"));
    }
    if roots != 1 {
        return Err(format!("{roots} root elements"));
    }
    Ok(out)
}

#[test]
fn urdf_is_well_formed_and_a_tree() {
    for (js, name) in [(toy(), "toy & \"friends\""), (hand_chain(), "chain")] {
        let m = build_model(&js, &ModelParams::default());
        let urdf = to_urdf(&m, 0.0005, name);
        let els = parse_xml(&urdf).unwrap_or_else(|e| panic!("{e}\n{urdf}"));
        assert_eq!(els[0].0, "robot");
        let attr = |e: &Element, k: &str| e.1.iter().find(|a| a.0 == k).map(|a| a.1.clone());
        let links: Vec<String> = els
            .iter()
            .filter(|e| e.0 == "link")
            .filter_map(|e| attr(e, "name"))
            .collect();
        assert_eq!(links.len(), m.bodies.len() + 1);
        let mut sorted = links.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), links.len(), "unique link names");
        // Every joint's parent and child links exist, and every link but world is a child once.
        let parents: Vec<String> = els
            .iter()
            .filter(|e| e.0 == "parent")
            .filter_map(|e| attr(e, "link"))
            .collect();
        let children: Vec<String> = els
            .iter()
            .filter(|e| e.0 == "child")
            .filter_map(|e| attr(e, "link"))
            .collect();
        assert!(parents.iter().chain(&children).all(|l| links.contains(l)));
        let mut c = children.clone();
        c.sort();
        c.dedup();
        assert_eq!(c.len(), children.len(), "a link is the child of one joint");
        assert_eq!(children.len(), links.len() - 1, "every body is attached");
        let joints: Vec<&Element> = els.iter().filter(|e| e.0 == "joint").collect();
        let revolute = joints
            .iter()
            .filter(|e| attr(e, "type").as_deref() == Some("revolute"))
            .count();
        let expect = m
            .joints
            .iter()
            .filter(|j| j.in_tree && j.kind == JointKind::Revolute)
            .count();
        assert_eq!(revolute, expect);
        assert!(els
            .iter()
            .filter(|e| e.0 == "limit")
            .all(|e| attr(e, "lower").is_some() && attr(e, "effort").is_some()));
        assert!(urdf.contains("<axis xyz=\"0 0 1\"/>"));
    }
}

#[test]
fn dot_has_nodes_edges_and_clusters() {
    let m = build_model(&toy(), &ModelParams::default());
    let d = to_dot(&m);
    assert!(d.starts_with("digraph articulate {") && d.trim_end().ends_with('}'));
    for b in &m.bodies {
        assert!(d.contains(&format!("b{} [label=", b.id)), "node {}", b.id);
    }
    for j in &m.joints {
        assert!(d.contains(&format!(
            "b{} -> b{} [label=\"J{} {}",
            j.parent,
            j.child,
            j.id,
            j.kind.name()
        )));
    }
    for o in &m.objects {
        assert!(d.contains(&format!("subgraph cluster_object_{} {{", o.id)));
    }
    assert_eq!(d.matches('{').count(), d.matches('}').count());
}
