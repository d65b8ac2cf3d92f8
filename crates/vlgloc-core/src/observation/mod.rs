//! What the robot observed: the labels each camera's recognizer reported (L_i,
//! [`detections`]), a 2-D laser scan Z_s ([`scan`]), a map's sample frames that store both
//! with their ground truth ([`frame`]), and pose lists ([`poses_csv`]). A detection may say
//! where in the image its label is ([`extent`]); [`recognition`] is the whole report of the
//! recognizer behind a frame's detections.

pub mod detections;
pub mod extent;
pub mod frame;
pub mod poses_csv;
pub mod recognition;
pub mod scan;

pub use detections::{Detections, LabelExtents, ResolvedDetections};
pub use extent::Extent;
pub use frame::SampleFrame;
pub use recognition::{
    CameraRecognition, LocatedLabel, MatchKind, NameMatch, Recognition, TokenUsage,
};
pub use scan::Scan;
