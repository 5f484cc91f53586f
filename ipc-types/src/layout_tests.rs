//! Pins the size and alignment of every payload, so a layout change is deliberate (and comes with a
//! new [`crate::PROTOCOL_VERSION`]).

use std::mem::{align_of, size_of};

use crate::arm::*;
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
        Resource => (20, 4),
        ReplyStatus => (4, 4),
        Name => (44, 4),
        FileRef => (132, 4),
        Message => (260, 4),
        SimClock => (40, 8),
        LaserScan => (2864, 8),
        BodyState => (144, 8),
        DriveCommand => (48, 8),
        PtuJointCommand => (56, 8),
        PtuJointState => (48, 8),
        ContactTruth => (120, 8),
        SimTruth => (1632, 8),
        BaseCommand => (80, 8),
        BaseState => (456, 8),
        CostRequestHeader => (40, 8),
        CostTarget => (40, 8),
        CostReplyHeader => (24, 8),
        CostEstimate => (32, 8),
        PtuCommand => (104, 8),
        PtuState => (328, 8),
        ImageHeader => (112, 8),
        ParamArg => (176, 4),
        TargetArg => (56, 8),
        RemoteOrigin => (88, 8),
        PoolCommand => (3912, 8),
        PoolReply => (480, 8),
        PoolStatus => (152, 8),
        PoolListingHeader => (56, 8),
        Presence => (72, 8),
        ExecStatus => (40, 8),
        RunHeader => (3016, 8),
        Control => (24, 8),
        Progress => (80, 8),
        RunResult => (1720, 8),
        Utterance => (288, 8),
        ElCommandHeader => (208, 8),
        ElReply => (304, 8),
        ElEvent => (384, 8),
        WmObject => (608, 8),
        WmObservation => (312, 8),
        WmCommand => (640, 8),
        WmReply => (296, 8),
        WmChange => (40, 8),
        WmSnapshotHeader => (32, 8),
        TextureHeader => (168, 8),
        ArmCommand => (120, 8),
        ArmState => (392, 8),
        ArmJointCommand => (80, 8),
        ArmJointState => (80, 8),
    }
}

#[test]
fn image_payload_length_follows_its_format() {
    let h = ImageHeader {
        width: 640,
        height: 480,
        format: PixelFormat::Rgb8.into(),
        ..Default::default()
    };
    assert_eq!(h.payload_len(), 640 * 480 * 3);
}

#[test]
fn a_hostile_pictures_size_is_more_than_any_picture_not_a_wrapped_small_number() {
    // Found by fuzzing (fuzz/regressions/catalogue/): u32::MAX² × 3 overflowed, and wrapped in a
    // release build to a length a small picture passes, so the search read past its pixels.
    let h = ImageHeader {
        width: u32::MAX,
        height: u32::MAX,
        format: PixelFormat::Rgb8.into(),
        ..Default::default()
    };
    assert_eq!(h.payload_len(), usize::MAX);
}

#[test]
fn payload_type_names_carry_the_protocol_version() {
    // The name iceoryx2 records for a payload (its derive's default: the Rust path).
    let name = std::any::type_name::<PoolStatus>();
    assert!(
        name.contains(&crate::version_segment()),
        "{name} lacks {}: rename the module `v{}` in lib.rs",
        crate::version_segment(),
        crate::PROTOCOL_VERSION
    );
}
