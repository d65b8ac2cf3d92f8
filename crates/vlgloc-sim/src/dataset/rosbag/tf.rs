//! The TF tree of a bag (`tf2_msgs/TFMessage` on `/tf_static` and `/tf`), for the one
//! thing the import needs from it: where the laser is mounted on the robot.

use super::messages::{Quaternion, TfMessage};
use nalgebra::{Isometry3, Quaternion as NQuaternion, Translation3, UnitQuaternion, Vector3};
use std::collections::BTreeMap;

/// Each frame's parent and its pose in that parent (a tree: one parent per child).
#[derive(Clone, Debug, Default)]
pub struct TfTree {
    parent: BTreeMap<String, (String, Isometry3<f64>)>,
}

/// TF frame ids with a leading slash (ROS 1 habit) name the same frame.
pub fn frame_name(id: &str) -> &str {
    id.trim_start_matches('/')
}

pub fn isometry(translation: [f64; 3], rotation: Quaternion) -> Isometry3<f64> {
    let [x, y, z, w] = rotation;
    Isometry3::from_parts(
        Translation3::new(translation[0], translation[1], translation[2]),
        UnitQuaternion::from_quaternion(NQuaternion::new(w, x, y, z)),
    )
}

impl TfTree {
    /// Add every transform of a message; a later transform of the same child replaces the
    /// earlier one unless `keep_first`.
    pub fn add(&mut self, msg: &TfMessage, keep_first: bool) {
        for t in &msg.transforms {
            let child = frame_name(&t.child_frame_id).to_string();
            if keep_first && self.parent.contains_key(&child) {
                continue;
            }
            let parent = frame_name(&t.header.frame_id).to_string();
            if parent == child {
                continue;
            }
            self.parent
                .insert(child, (parent, isometry(t.translation, t.rotation)));
        }
    }

    /// Add the frames of `other` that this tree lacks.
    pub fn merge_missing(&mut self, other: &TfTree) {
        for (child, edge) in &other.parent {
            self.parent
                .entry(child.clone())
                .or_insert_with(|| edge.clone());
        }
    }

    pub fn is_empty(&self) -> bool {
        self.parent.is_empty()
    }

    /// The frames the tree knows.
    pub fn frames(&self) -> Vec<String> {
        let mut f: Vec<String> = self
            .parent
            .iter()
            .flat_map(|(c, (p, _))| [c.clone(), p.clone()])
            .collect();
        f.sort();
        f.dedup();
        f
    }

    /// The pose of `frame` in its root, and the root's name.
    fn to_root(&self, frame: &str) -> (String, Isometry3<f64>) {
        let mut pose = Isometry3::identity();
        let mut f = frame.to_string();
        for _ in 0..1000 {
            match self.parent.get(&f) {
                Some((p, t)) => {
                    pose = t * pose;
                    f = p.clone();
                }
                None => break,
            }
        }
        (f, pose)
    }

    /// The pose of `source` in `target` (`T_target_source`), when both hang in one tree.
    pub fn lookup(&self, target: &str, source: &str) -> Option<Isometry3<f64>> {
        let (target, source) = (frame_name(target), frame_name(source));
        if target == source {
            return Some(Isometry3::identity());
        }
        let (rt, t) = self.to_root(target);
        let (rs, s) = self.to_root(source);
        (rt == rs).then(|| t.inverse() * s)
    }
}

/// A 3-D mounting seen from above: [x, y, heading] in the parent's ground plane, and
/// whether the child's z axis points down (an upside-down laser sees its beams mirrored).
pub fn planar(pose: &Isometry3<f64>) -> ([f64; 3], bool) {
    let r = pose.rotation.to_rotation_matrix();
    let m = r.matrix();
    let x_axis: Vector3<f64> = m.column(0).into();
    let heading = x_axis.y.atan2(x_axis.x);
    let t = pose.translation.vector;
    ([t.x, t.y, heading], m[(2, 2)] < 0.0)
}

#[cfg(test)]
mod tests {
    use super::super::messages::{Header, TransformStamped};
    use super::*;

    fn edge(parent: &str, child: &str, t: [f64; 3], yaw: f64) -> TransformStamped {
        TransformStamped {
            header: Header {
                frame_id: parent.into(),
                ..Default::default()
            },
            child_frame_id: child.into(),
            translation: t,
            rotation: [0.0, 0.0, (yaw / 2.0).sin(), (yaw / 2.0).cos()],
        }
    }

    #[test]
    fn chains_and_inverse_lookups() {
        let mut tf = TfTree::default();
        tf.add(
            &TfMessage {
                transforms: vec![
                    edge(
                        "/base_link",
                        "mount",
                        [1.0, 0.0, 0.5],
                        std::f64::consts::FRAC_PI_2,
                    ),
                    edge("mount", "laser", [1.0, 0.0, 0.0], 0.0),
                    edge("base_link", "camera", [0.0, 0.0, 1.0], 0.0),
                ],
            },
            false,
        );
        let (p, flipped) = planar(&tf.lookup("base_link", "laser").unwrap());
        assert!(
            (p[0] - 1.0).abs() < 1e-12 && (p[1] - 1.0).abs() < 1e-12,
            "{p:?}"
        );
        assert!((p[2] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!(!flipped);
        // Sideways through the common parent, and the inverse.
        let c = tf.lookup("camera", "laser").unwrap();
        assert!((c.translation.vector.z + 0.5).abs() < 1e-12, "{c:?}");
        let back = tf.lookup("laser", "base_link").unwrap();
        assert!(
            (back * tf.lookup("base_link", "laser").unwrap())
                .translation
                .vector
                .norm()
                < 1e-12
        );
        assert!(tf.lookup("base_link", "nowhere").is_none());
        assert_eq!(tf.frames(), ["base_link", "camera", "laser", "mount"]);
    }

    #[test]
    fn upside_down_is_seen() {
        let pose = isometry([0.0; 3], [1.0, 0.0, 0.0, 0.0]); // 180° about x
        let (p, flipped) = planar(&pose);
        assert!(flipped);
        assert!(p[2].abs() < 1e-12);
    }
}
