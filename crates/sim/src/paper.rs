//! The five objects of the paper's experiments (Katz & Brock 2008, Fig. 6 and 7), sized for a
//! 640×480 overhead view.
//!
//! Link frames: a revolute child's origin is its pivot; links of the tools lie along +x from the
//! pivot. Joint value 0 is "closed"; positive values open the tool, up to at least 90° (the
//! paper's manipulation task forms a right angle between the links).

use std::f64::consts::{FRAC_PI_2, PI};

use crate::geom::{circle, ellipse, mirror_y, polygon, rect, scale_polygon, Polygon, Pose2};
use crate::object::{JointKind, JointSpec, LinkSpec, Material, ObjectSpec, Part};

/// Names accepted by [`paper_object`].
pub const PAPER_OBJECTS: [&str; 5] = ["scissors", "shears", "pliers", "stapler", "toy"];

/// One of the paper's objects by name (see [`PAPER_OBJECTS`]).
pub fn paper_object(name: &str) -> Option<ObjectSpec> {
    match name {
        "scissors" => Some(scissors()),
        "shears" => Some(shears()),
        "pliers" => Some(pliers()),
        "stapler" => Some(stapler()),
        "toy" => Some(toy()),
        _ => None,
    }
}

pub(crate) fn part(polygons: Vec<Polygon>, material: Material) -> Part {
    Part::new(polygons, material)
}

fn scaled(parts: Vec<Part>, s: f64) -> Vec<Part> {
    parts
        .into_iter()
        .map(|p| {
            Part::new(
                p.polygons.iter().map(|l| scale_polygon(l, s)).collect(),
                p.material,
            )
        })
        .collect()
}

fn mirrored(parts: &[Part]) -> Vec<Part> {
    let flip = |r: &Option<[f64; 4]>| r.map(|r| [r[0], -r[3], r[2], -r[1]]);
    parts
        .iter()
        .map(|p| {
            let material = match &p.material {
                Material::Metal {
                    color,
                    scratches,
                    spots,
                    etched,
                } => Material::Metal {
                    color: *color,
                    scratches: *scratches,
                    spots: *spots,
                    etched: flip(etched),
                },
                Material::Plastic {
                    color,
                    speckles,
                    embossed,
                } => Material::Plastic {
                    color: *color,
                    speckles: *speckles,
                    embossed: flip(embossed),
                },
                other => other.clone(),
            };
            Part::new(p.polygons.iter().map(|l| mirror_y(l)).collect(), material)
        })
        .collect()
}

pub(crate) fn revolute(
    name: &str,
    parent: usize,
    child: usize,
    at: Pose2,
    limits: [f64; 2],
) -> JointSpec {
    JointSpec {
        name: name.into(),
        kind: JointKind::Revolute,
        parent,
        child,
        parent_from_joint: at,
        limits,
    }
}

/// Bar from `x0` to `x1` along x with semicircular ends.
pub(crate) fn stadium(x0: f64, x1: f64, half_width: f64) -> Polygon {
    let mut pts = Vec::new();
    let n = 12;
    for i in 0..=n {
        let a = -FRAC_PI_2 + PI * i as f64 / n as f64;
        pts.push([x1 + half_width * a.cos(), half_width * a.sin()]);
    }
    for i in 0..=n {
        let a = FRAC_PI_2 + PI * i as f64 / n as f64;
        pts.push([x0 + half_width * a.cos(), half_width * a.sin()]);
    }
    pts
}

pub(crate) const STEEL: [f32; 3] = [176.0, 179.0, 184.0];
const DARK_STEEL: [f32; 3] = [116.0, 119.0, 126.0];
pub(crate) const SCREW: [f32; 3] = [150.0, 150.0, 154.0];

/// Scissors, about 170 px long: two links, each a blade and a finger ring crossing at the pivot.
/// Metal blades, orange plastic handles; the upper link carries the pivot screw.
pub fn scissors() -> ObjectSpec {
    let s = 0.96;
    let blade = polygon(&[
        (-16.0, -4.0),
        (-10.0, -10.0),
        (4.0, -12.0),
        (30.0, -11.0),
        (60.0, -7.5),
        (84.0, -3.5),
        (97.0, 0.5),
        (86.0, 2.5),
        (40.0, 3.5),
        (0.0, 4.5),
        (-16.0, 4.0),
    ]);
    let shank = polygon(&[
        (-10.0, -5.0),
        (-30.0, -1.0),
        (-45.0, 4.0),
        (-48.0, 17.0),
        (-32.0, 11.0),
        (-10.0, 7.0),
    ]);
    let ring = vec![
        ellipse([-62.0, 14.0], 19.0, 13.5, -0.15, 40),
        ellipse([-62.5, 14.5], 11.5, 6.5, -0.15, 40),
    ];
    // Etched brand text on the blade near the pivot.
    let metal = Material::Metal {
        color: STEEL,
        scratches: 0.8,
        spots: 0.7,
        etched: Some([10.0, -9.0, 44.0, -1.0]),
    };
    let orange = Material::Plastic {
        color: [222.0, 92.0, 30.0],
        speckles: 0.85,
        embossed: Some([-44.0, -1.0, -14.0, 7.0]),
    };
    let handle = vec![part(vec![shank], orange.clone()), part(ring, orange)];
    let mut lower = vec![part(vec![blade.clone()], metal.clone())];
    lower.extend(handle.iter().cloned());
    let mut upper = vec![part(vec![blade], metal)];
    upper.extend(mirrored(&handle));
    upper.push(part(
        vec![circle([0.0, 0.0], 5.0, 20)],
        Material::Screw { color: SCREW },
    ));
    ObjectSpec {
        name: "scissors".into(),
        links: vec![
            LinkSpec::new("lower_half", 0, scaled(lower, s)),
            LinkSpec::new("upper_half", 1, scaled(upper, s)),
        ],
        joints: vec![revolute("pivot", 0, 1, Pose2::IDENTITY, [0.0, 1.8])],
        texture_seed: 0x5C15_5025,
    }
}

/// Garden shears, about 340 px long: heavy dark blades, long straight handles with red rubber grips.
pub fn shears() -> ObjectSpec {
    let blade = polygon(&[
        (-22.0, -7.0),
        (-14.0, -18.0),
        (8.0, -21.0),
        (60.0, -19.0),
        (110.0, -13.0),
        (150.0, -6.0),
        (176.0, 0.5),
        (155.0, 4.0),
        (70.0, 6.0),
        (0.0, 7.0),
        (-22.0, 6.0),
    ]);
    let shank = polygon(&[(-14.0, -8.0), (-62.0, -2.0), (-66.0, 17.0), (-14.0, 12.0)]);
    let grip = polygon(&[
        (-58.0, -3.5),
        (-150.0, 8.0),
        (-161.0, 13.0),
        (-162.0, 24.0),
        (-152.0, 29.0),
        (-58.0, 16.5),
    ]);
    let metal = Material::Metal {
        color: DARK_STEEL,
        scratches: 0.75,
        spots: 0.55,
        etched: Some([16.0, -15.0, 92.0, -7.0]),
    };
    let rubber = Material::Rubber {
        color: [165.0, 36.0, 32.0],
        nub_spacing: 6.0,
    };
    let handle = vec![part(vec![shank], metal.clone()), part(vec![grip], rubber)];
    let mut lower = vec![part(vec![blade.clone()], metal.clone())];
    lower.extend(handle.iter().cloned());
    let mut upper = vec![part(vec![blade], metal)];
    upper.extend(mirrored(&handle));
    upper.push(part(
        vec![circle([0.0, 0.0], 9.0, 24)],
        Material::Screw { color: SCREW },
    ));
    ObjectSpec {
        name: "shears".into(),
        links: vec![
            LinkSpec::new("lower_half", 0, lower),
            LinkSpec::new("upper_half", 1, upper),
        ],
        joints: vec![revolute("pivot", 0, 1, Pose2::IDENTITY, [0.0, 1.75])],
        texture_seed: 0x5EA2_5001,
    }
}

/// Pliers: handles of about 185 px with blue rubber grips, jaws of about 45 px, the pivot right
/// behind the jaws.
pub fn pliers() -> ObjectSpec {
    let jaw = polygon(&[
        (-4.0, -12.0),
        (14.0, -12.5),
        (32.0, -9.5),
        (43.0, -5.0),
        (45.0, -1.0),
        (42.0, 0.5),
        (0.0, 0.5),
    ]);
    let boss = circle([0.0, 0.0], 13.0, 28);
    let shank = polygon(&[
        (-6.0, -8.0),
        (-40.0, 2.0),
        (-76.0, 8.0),
        (-78.0, 20.0),
        (-40.0, 14.0),
        (-6.0, 10.0),
    ]);
    let grip = polygon(&[
        (-70.0, 5.5),
        (-178.0, 14.0),
        (-188.0, 20.0),
        (-186.0, 30.0),
        (-176.0, 32.0),
        (-70.0, 21.0),
    ]);
    let metal = Material::Metal {
        color: [128.0, 130.0, 136.0],
        scratches: 0.85,
        spots: 0.8,
        etched: None,
    };
    let grip_mat = Material::Rubber {
        color: [38.0, 72.0, 170.0],
        nub_spacing: 5.0,
    };
    let lower = vec![
        part(vec![jaw], metal.clone()),
        part(vec![boss], metal.clone()),
        part(vec![shank], metal),
        part(vec![grip], grip_mat),
    ];
    let mut upper = mirrored(&lower);
    upper.push(part(
        vec![circle([0.0, 0.0], 6.0, 20)],
        Material::Screw { color: SCREW },
    ));
    ObjectSpec {
        name: "pliers".into(),
        links: vec![
            LinkSpec::new("lower_half", 0, lower),
            LinkSpec::new("upper_half", 1, upper),
        ],
        joints: vec![revolute("pivot", 0, 1, Pose2::IDENTITY, [0.0, 1.7])],
        texture_seed: 0x9115_2500,
    }
}

/// Stapler lying on its side, about 220 px: a black base and a blue top arm hinged at one end
/// (nothing extends past the hinge).
pub fn stapler() -> ObjectSpec {
    let base_body = polygon(&[
        (-10.0, -4.0),
        (-8.0, -24.0),
        (0.0, -31.0),
        (196.0, -31.0),
        (210.0, -28.0),
        (220.0, -18.0),
        (218.0, -6.0),
        (208.0, -2.0),
        (-10.0, -2.0),
    ]);
    let base = vec![
        part(
            vec![base_body],
            Material::Plastic {
                color: [42.0, 42.0, 46.0],
                speckles: 0.6,
                embossed: None,
            },
        ),
        part(
            vec![rect(6.0, -9.0, 200.0, -3.5)],
            Material::Metal {
                color: STEEL,
                scratches: 0.5,
                spots: 0.5,
                etched: None,
            },
        ),
        part(
            vec![rect(70.0, -27.0, 150.0, -14.0)],
            Material::Label {
                background: [232.0, 226.0, 205.0],
                ink: [30.0, 30.0, 60.0],
            },
        ),
        part(
            vec![circle([0.0, 0.0], 9.0, 24)],
            Material::Metal {
                color: STEEL,
                scratches: 0.3,
                spots: 0.3,
                etched: None,
            },
        ),
    ];
    let arm_body = polygon(&[
        (-10.0, 2.0),
        (0.0, 3.0),
        (196.0, 3.0),
        (212.0, 6.0),
        (219.0, 14.0),
        (214.0, 24.0),
        (196.0, 28.0),
        (20.0, 28.0),
        (0.0, 24.0),
        (-10.0, 14.0),
    ]);
    let arm = vec![
        part(
            vec![arm_body],
            Material::Plastic {
                color: [45.0, 85.0, 165.0],
                speckles: 0.4,
                embossed: None,
            },
        ),
        part(
            vec![rect(20.0, 3.5, 192.0, 8.5)],
            Material::Metal {
                color: STEEL,
                scratches: 0.5,
                spots: 0.4,
                etched: None,
            },
        ),
        part(
            vec![rect(118.0, 12.0, 178.0, 23.0)],
            Material::Label {
                background: [240.0, 240.0, 238.0],
                ink: [185.0, 28.0, 30.0],
            },
        ),
        part(
            vec![circle([0.0, 0.0], 5.5, 20)],
            Material::Screw { color: SCREW },
        ),
    ];
    ObjectSpec {
        name: "stapler".into(),
        links: vec![LinkSpec::new("base", 0, base), LinkSpec::new("arm", 1, arm)],
        joints: vec![revolute("hinge", 0, 1, Pose2::IDENTITY, [0.0, 2.0])],
        texture_seed: 0x57A9_1E25,
    }
}

/// The custom wooden toy: a board, a block sliding along it (prismatic), an arm hinged at the
/// board's end and an arm hinged on the block (both revolute). Texture close to the wood table.
pub fn toy() -> ObjectSpec {
    let wood = |color: [f32; 3], grain_period: f32, knots: u32| Material::Wood {
        color,
        grain_period,
        knots,
    };
    let screw = || {
        part(
            vec![circle([0.0, 0.0], 5.0, 20)],
            Material::Screw {
                color: [92.0, 90.0, 88.0],
            },
        )
    };
    let board = vec![part(
        vec![rect(-110.0, -22.0, 110.0, 22.0)],
        wood([190.0, 146.0, 98.0], 6.5, 3),
    )];
    let block = vec![part(
        vec![rect(-32.0, -28.0, 32.0, 28.0)],
        wood([170.0, 122.0, 78.0], 5.5, 1),
    )];
    let arm_a = vec![
        part(
            vec![stadium(0.0, 112.0, 13.0)],
            wood([162.0, 114.0, 72.0], 7.0, 2),
        ),
        screw(),
    ];
    let arm_b = vec![
        part(
            vec![stadium(0.0, 100.0, 12.0)],
            wood([184.0, 138.0, 92.0], 6.0, 2),
        ),
        screw(),
    ];
    // Wooden pieces are thick: longer drop shadows than the flat tools.
    let thick = 2.0;
    ObjectSpec {
        name: "toy".into(),
        links: vec![
            LinkSpec::new("board", 0, board).with_thickness(thick),
            LinkSpec::new("block", 2, block).with_thickness(thick),
            LinkSpec::new("end_arm", 1, arm_a).with_thickness(thick),
            LinkSpec::new("block_arm", 3, arm_b).with_thickness(thick),
        ],
        joints: vec![
            JointSpec {
                name: "slide".into(),
                kind: JointKind::Prismatic,
                parent: 0,
                child: 1,
                parent_from_joint: Pose2::IDENTITY,
                limits: [-60.0, 60.0],
            },
            revolute("end_hinge", 0, 2, Pose2::new(-96.0, 0.0, PI), [-1.1, 1.1]),
            revolute(
                "block_hinge",
                1,
                3,
                Pose2::new(0.0, 14.0, FRAC_PI_2),
                [-1.1, 1.1],
            ),
        ],
        texture_seed: 0x70E0_0D00,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_paper_objects_are_valid() {
        for name in PAPER_OBJECTS {
            let o = paper_object(name).unwrap();
            o.validate().unwrap();
            assert_eq!(o.name, name);
        }
        assert!(paper_object("hammer").is_none());
        let toy = toy();
        assert_eq!(toy.links.len(), 4);
        assert_eq!(
            toy.joints
                .iter()
                .filter(|j| j.kind == JointKind::Prismatic)
                .count(),
            1
        );
    }

    #[test]
    fn sizes_match_the_paper() {
        let extent = |name: &str| {
            let o = paper_object(name).unwrap();
            let poses = o.link_poses(&Pose2::IDENTITY, &vec![0.0; o.joints.len()]);
            let mut b = [f64::INFINITY, f64::NEG_INFINITY];
            for (l, p) in o.links.iter().zip(&poses) {
                for v in l.vertices() {
                    let q = p.apply(v);
                    b = [b[0].min(q[0]), b[1].max(q[0])];
                }
            }
            b[1] - b[0]
        };
        assert!((160.0..185.0).contains(&extent("scissors")));
        assert!((310.0..350.0).contains(&extent("shears")));
        assert!((200.0..250.0).contains(&extent("pliers")));
        assert!((210.0..240.0).contains(&extent("stapler")));
    }
}
