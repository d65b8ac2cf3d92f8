//! Which topic plays which part in an import, checked against the bag; and, for a bag given
//! without topics, its listing and a suggested command.

use super::bag::{Bag, TopicInfo};
use super::messages::{self, Message, normalize_type};
use vlgloc_core::{Error, Result};

/// What a topic is used for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    Scan,
    Image,
    Odometry,
    GroundTruth,
}

impl Role {
    pub fn flag(self) -> &'static str {
        match self {
            Role::Scan => "--scan-topic",
            Role::Image => "--image-topics",
            Role::Odometry => "--odom-topic",
            Role::GroundTruth => "--ground-truth-topic",
        }
    }

    pub fn types(self) -> &'static [&'static str] {
        match self {
            Role::Scan => &[messages::LASER_SCAN],
            Role::Image => &messages::IMAGE_TYPES,
            Role::Odometry | Role::GroundTruth => &messages::POSE_TYPES,
        }
    }
}

/// The topic `name` of `bag`, checked for `role`: it exists, is CDR and has a type the role
/// reads. Errors list what the bag has instead.
pub fn check<'b>(bag: &'b Bag, name: &str, role: Role) -> Result<&'b TopicInfo> {
    let at = bag.path.display().to_string();
    let Some(t) = bag.topic(name) else {
        let fitting: Vec<&str> = bag
            .topics
            .iter()
            .filter(|t| role.types().contains(&normalize_type(&t.type_name)))
            .map(|t| t.name.as_str())
            .collect();
        return Err(Error::invalid(format!(
            "{at}: {} {name}: no such topic; topics of a fitting type: {}",
            role.flag(),
            if fitting.is_empty() {
                "none".to_string()
            } else {
                fitting.join(", ")
            }
        )));
    };
    if !t.serialization.is_empty() && t.serialization != "cdr" {
        return Err(Error::invalid(format!(
            "{at}: topic {name} is serialised as {:?}; vlgloc decodes CDR only",
            t.serialization
        )));
    }
    let ty = normalize_type(&t.type_name);
    if !role.types().contains(&ty) {
        let known = if Message::is_known_type(ty) {
            ""
        } else {
            " (a message type vlgloc does not decode)"
        };
        return Err(Error::invalid(format!(
            "{at}: {} {name} has type {}{known}; it must be {}",
            role.flag(),
            t.type_name,
            role.types().join(" or ")
        )));
    }
    if t.count == 0 {
        return Err(Error::invalid(format!(
            "{at}: {} {name} has no message",
            role.flag()
        )));
    }
    Ok(t)
}

/// A bag's listing, for `vlgloc import rosbag BAG` without topics.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Overview {
    pub topics: Vec<ListedTopic>,
    /// A command that imports the bag's likely topics, when it has a scan or cameras.
    pub suggestion: Option<String>,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct ListedTopic {
    #[serde(flatten)]
    pub topic: TopicInfo,
    /// Whether vlgloc decodes its type.
    pub decoded: bool,
}

/// List a bag's topics; an error when none of them is of a type vlgloc reads.
pub fn overview(bag: &Bag, out_hint: &str) -> Result<Overview> {
    let topics: Vec<ListedTopic> = bag
        .topics
        .iter()
        .map(|t| ListedTopic {
            topic: t.clone(),
            decoded: Message::is_known_type(&t.type_name),
        })
        .collect();
    let usable = |role: Role| -> Vec<&TopicInfo> {
        bag.topics
            .iter()
            .filter(|t| t.count > 0 && role.types().contains(&normalize_type(&t.type_name)))
            .collect()
    };
    let scans = usable(Role::Scan);
    let images = usable(Role::Image);
    if scans.is_empty() && images.is_empty() {
        let list: Vec<String> = bag
            .topics
            .iter()
            .map(|t| format!("{} ({}, {})", t.name, t.type_name, t.count))
            .collect();
        return Err(Error::invalid(format!(
            "{}: no usable topic: a frame needs a sensor_msgs/msg/LaserScan or camera images (sensor_msgs/msg/Image, sensor_msgs/msg/CompressedImage); the bag has {}",
            bag.path.display(),
            if list.is_empty() {
                "no topic".into()
            } else {
                list.join(", ")
            }
        )));
    }
    let mut cmd = format!(
        "vlgloc import rosbag {} --out {out_hint}",
        shell_word(&bag.path.display().to_string())
    );
    if let Some(s) = scans.first() {
        cmd.push_str(&format!(" --scan-topic {}", shell_word(&s.name)));
    }
    if !images.is_empty() {
        // One topic per camera: prefer compressed streams when a camera has both.
        let mut chosen: Vec<&str> = vec![];
        for t in &images {
            let base = t.name.trim_end_matches("/compressed");
            let twin = images
                .iter()
                .any(|o| o.name != t.name && o.name.trim_end_matches("/compressed") == base);
            if twin && !t.name.ends_with("/compressed") {
                continue;
            }
            chosen.push(&t.name);
        }
        cmd.push_str(&format!(
            " --image-topics {}",
            shell_word(&chosen.join(","))
        ));
    }
    let odom = usable(Role::Odometry);
    if let Some(o) = odom
        .iter()
        .find(|t| normalize_type(&t.type_name) == messages::ODOMETRY && t.name.contains("odom"))
        .or(odom
            .iter()
            .find(|t| normalize_type(&t.type_name) == messages::ODOMETRY))
    {
        cmd.push_str(&format!(" --odom-topic {}", shell_word(&o.name)));
    }
    if let Some(g) = odom.iter().find(|t| {
        let n = t.name.to_ascii_lowercase();
        n.contains("ground_truth") || n.contains("groundtruth") || n.ends_with("/gt")
    }) {
        cmd.push_str(&format!(" --ground-truth-topic {}", shell_word(&g.name)));
    }
    cmd.push_str(" --map MAPDIR");
    Ok(Overview {
        topics,
        suggestion: Some(cmd),
    })
}

/// `s` quoted for a POSIX shell when it needs it.
fn shell_word(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-,:=+@%".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}
