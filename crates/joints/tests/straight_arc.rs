//! A slide whose tracks carry a rotation far below what any measurement resolves is a prismatic
//! joint, not a revolute one about a point thousands of pixels away.

use articulate_joints::synth::{body_set, grid, Pose, SynthBody};
use articulate_joints::{find_joints, JointParams, Relation};

fn slide_with_turn(turn_rad: f64, pivot_distance: f64) -> (Relation, String) {
    let frames = 40;
    let board = SynthBody::new(grid(60.0, 100.0, 12, 3, 8.0), vec![Pose::IDENTITY; frames]);
    // The block moves 50 px along +x; a rotation of `turn_rad` in all, about a point
    // `pivot_distance` below the block, bends the path into an arc of that radius.
    let block_pts = grid(80.0, 130.0, 6, 5, 8.0);
    let centre = [100.0, 146.0 + pivot_distance];
    let poses = (0..frames)
        .map(|k| {
            let s = k as f64 / (frames - 1) as f64;
            if turn_rad == 0.0 {
                Pose::translation([50.0 * s, 0.0])
            } else {
                Pose::rotation_about(centre, -turn_rad * s)
            }
        })
        .collect();
    let block = SynthBody::new(block_pts, poses);
    let set = body_set(640, 480, &[board, block], 0.1, 3);
    let joints = find_joints(set, &JointParams::default()).unwrap();
    let pair = &joints.pairs[0];
    (pair.relation, pair.note.clone())
}

#[test]
fn an_arc_straight_at_the_noise_level_is_a_slide() {
    // 50 px of travel on a radius of 5000 px: the sagitta is 0.06 px, below the 0.1 px noise.
    let (relation, note) = slide_with_turn(0.01, 5000.0);
    assert_eq!(relation, Relation::Prismatic, "{note}");
    assert!(note.contains("straight"), "{note}");
    let (relation, _) = slide_with_turn(0.0, 0.0);
    assert_eq!(relation, Relation::Prismatic);
}

#[test]
fn a_visible_arc_stays_revolute() {
    // 0.5 rad about a pivot 100 px away: a sagitta of 3 px.
    let (relation, note) = slide_with_turn(0.5, 100.0);
    assert_eq!(relation, Relation::Revolute, "{note}");
    assert!(note.is_empty());
}
