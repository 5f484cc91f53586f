//! Pins the size and alignment of every payload, so a layout change is deliberate (and comes with a
//! new [`crate::PROTOCOL_VERSION`]).

use std::mem::{align_of, size_of};

use crate::base::*;
use crate::common::*;
use crate::el::*;
use crate::executor::*;
use crate::pool::*;
use crate::ptu::*;
use crate::sim::*;
use crate::world::*;

macro_rules! pin {
    ($($ty:ty => ($size:expr, $align:expr)),* $(,)?) => {{
        let mut wrong = Vec::new();
        $(
            let got = (size_of::<$ty>(), align_of::<$ty>());
            if got != ($size, $align) {
                wrong.push(format!("{}: size {}, align {} (pinned {}, {})",
                    stringify!($ty), got.0, got.1, $size, $align));
            }
        )*
        assert!(wrong.is_empty(), "layouts changed; bump PROTOCOL_VERSION and re-pin:\n{}", wrong.join("\n"));
    }};
}

#[test]
fn payload_layouts_are_pinned() {
    pin! {
        Stamp => (8, 8),
        Pose2 => (24, 8),
        PoseWithCovariance => (96, 8),
        Twist2 => (24, 8),
        Point3 => (24, 8),
        Resource => (4, 4),
        ReplyStatus => (4, 4),
        Name => (44, 4),
        FileRef => (132, 4),
        Message => (260, 4),
        SimClock => (32, 8),
        LaserScan => (2856, 8),
        BodyState => (136, 8),
        DriveCommand => (40, 8),
        PtuJointCommand => (48, 8),
        PtuJointState => (40, 8),
        BaseCommand => (72, 8),
        BaseState => (448, 8),
        CostRequestHeader => (32, 8),
        CostTarget => (40, 8),
        CostReplyHeader => (16, 8),
        CostEstimate => (32, 8),
        PtuCommand => (72, 8),
        PtuState => (320, 8),
        ImageHeader => (104, 8),
        ParamArg => (176, 4),
        TargetArg => (56, 8),
        RemoteOrigin => (32, 8),
        PoolCommand => (3576, 8),
        PoolReply => (464, 8),
        PoolStatus => (120, 8),
        PoolListingHeader => (32, 8),
        RemoteEvent => (64, 8),
        RunHeader => (3016, 8),
        Control => (16, 8),
        Progress => (72, 8),
        RunResult => (1712, 8),
        Utterance => (280, 8),
        ElCommandHeader => (184, 8),
        ElReply => (272, 8),
        ElEvent => (360, 8),
        WmObject => (568, 8),
        WmObservation => (304, 8),
        WmCommand => (592, 8),
        WmReply => (288, 8),
        WmChange => (32, 8),
        WmSnapshotHeader => (24, 8),
        TextureHeader => (144, 8),
    }
}

#[test]
fn image_payload_length_follows_its_format() {
    let h = ImageHeader {
        width: 640,
        height: 480,
        format: PixelFormat::Rgb8,
        ..Default::default()
    };
    assert_eq!(h.payload_len(), 640 * 480 * 3);
}
