//! The `arm_move` and `arm_point_object` uTasks: move MARY's arm — to joint angles, its tool's
//! tip to a world point (inverse kinematics in arm-control), or the tool pointing at a world
//! point or a world-model object — and wait until it is there (§5.1; world-and-bodies' `arm`).

use super::*;

pub(crate) const ARM_MOVE: UTaskKind = UTaskKind {
    spec: UTaskSpec {
        name: "arm_move",
        resource: "arm",
        description: "move the arm to joint angles, or its tool to (or pointing at) a world point, and wait until it is there",
        params: &[
            P::optional("joints", T::String, "seven angles [rad], comma-separated"),
            P::optional("x", T::Double, "[m] the world point, with y and z"),
            P::optional("y", T::Double, "[m]"),
            P::optional("z", T::Double, "[m]"),
            P::optional(
                "mode",
                T::String,
                "reach (default: the tip at the point) or point (the tool towards it)",
            ),
        ],
        returns: &[],
    },
    begin: begin_move,
};

pub(crate) const ARM_POINT_OBJECT: UTaskKind = UTaskKind {
    spec: UTaskSpec {
        name: "arm_point_object",
        resource: "arm",
        description: "point the arm's tool at a world-model object and wait until it does",
        params: &[P::optional(
            "object",
            T::Integer,
            "world-model id; absent: the Action's object",
        )],
        returns: &[],
    },
    begin: begin_point_object,
};

/// Seven comma-separated angles.
fn joints(text: &str) -> Result<[f64; ipc_types::arm::ARM_JOINTS], String> {
    let values: Vec<f64> = (text.split(',').map(|v| v.trim().parse::<f64>()))
        .collect::<Result<_, _>>()
        .map_err(|_| format!("parameter `joints` = `{text}` is not comma-separated numbers"))?;
    values.try_into().map_err(|v: Vec<f64>| {
        format!(
            "parameter `joints` has {} angles; the arm has {}",
            v.len(),
            ipc_types::arm::ARM_JOINTS
        )
    })
}

fn begin_move(x: &mut Executor, call: &Call, now: f64, out: &mut Vec<Output>) -> Begun {
    let p = &call.params;
    let id = x.command_id();
    let req = match p.get("joints").map(|j| j.trim()).filter(|j| !j.is_empty()) {
        Some(j) => ArmRequest::Joints {
            id,
            joints: joints(j).map_err(bad)?,
        },
        None => {
            let (px, py) = (need(p, "x").map_err(bad)?, need(p, "y").map_err(bad)?);
            let z = need(p, "z").map_err(bad)?;
            match p.get("mode").map(|m| m.trim()).unwrap_or("") {
                "" | "reach" => ArmRequest::To {
                    id,
                    x: px,
                    y: py,
                    z,
                },
                "point" => ArmRequest::At {
                    id,
                    x: px,
                    y: py,
                    z,
                },
                other => return Err(bad(format!("mode `{other}` is neither reach nor point"))),
            }
        }
    };
    out.push(Output::Arm(req));
    Ok(Some(motion(id, HalRequest::Arm(req), now)))
}

fn begin_point_object(x: &mut Executor, call: &Call, now: f64, out: &mut Vec<Output>) -> Begun {
    let Some(object) = object_or_actions(x, &call.params, "object")? else {
        return Err(bad(
            "no object to point at: none given, and the Action has none".into(),
        ));
    };
    let id = x.command_id();
    let req = ArmRequest::Object { id, object };
    out.push(Output::Arm(req));
    Ok(Some(motion(id, HalRequest::Arm(req), now)))
}

#[cfg(test)]
mod tests {
    use super::joints;

    #[test]
    fn joint_angles_are_seven_numbers() {
        assert_eq!(
            joints("0, 0.5,0,1,0,0,-1"),
            Ok([0.0, 0.5, 0.0, 1.0, 0.0, 0.0, -1.0])
        );
        assert!(
            joints("0,1")
                .expect_err("two")
                .contains("has 2 angles; the arm has 7")
        );
        assert!(joints("0,a,0,0,0,0,0").is_err());
    }
}
