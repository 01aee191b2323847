//! The printed form of a model: the TOML of SPEC §6 with comments showing the alternative key
//! forms of the platform bodies and, when absent, the optional `[actuator]` section.

use crate::platform_body::{inertia_elements, PlatformBody};
use crate::Model;

/// The serialized model `text` with the comment lines added (comments only: the text parses to
/// the same model).
pub(crate) fn annotate(text: &str, model: &Model) -> String {
    let mut out = String::with_capacity(text.len() + 1024);
    let mut section = String::new();
    for line in text.lines() {
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            section = name.to_string();
        }
        out.push_str(line);
        out.push('\n');
        let body = match section.as_str() {
            "platform" => Some(model.platform()),
            "payload" => model.payload(),
            _ => None,
        };
        if let Some(body) = body {
            annotate_body_line(&mut out, line, body);
        }
    }
    if model.actuator().is_none() {
        out.push_str(
            "\n# [actuator]            # optional drives, the same for the three legs\n\
             # gear_ratio = 100.0    # N: motor turns per joint turn\n\
             # rotor_inertia = 1.2e-4  # J_m, motor side (kg·m²): N²·J_m at the joint\n\
             # viscous = 2.0         # joint side (N·m·s/rad)\n\
             # coulomb = 5.0         # joint side (N·m), sign(θ̇), 0 at rest\n\
             # rated_torque = 600.0  # continuous, joint side (N·m), sizing only\n\
             # peak_torque = 1500.0  # joint side (N·m), sizing only\n\
             # max_speed = 3.0       # joint side (rad/s), sizing only\n",
        );
    }
    out
}

fn annotate_body_line(out: &mut String, line: &str, body: &PlatformBody) {
    let key = line.split('=').next().unwrap_or("").trim();
    let list = |v: &[f64]| {
        let items: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
        format!("[{}]", items.join(", "))
    };
    match key {
        "com_offset" => {
            let c = body.com_uvw();
            out.push_str(&format!(
                "# com = {}  # general form (u, v, w in m), instead of com_offset\n",
                list(c.as_slice())
            ));
        }
        "com" => out.push_str("# com_offset = ...  # centre of mass on w (m), instead of com\n"),
        "inertia" => {
            let i = inertia_elements(&body.inertia_uvw());
            out.push_str(&format!(
                "# inertia_full = {}  # general form [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] about the COM in uvw (kg·m²), instead of inertia\n",
                list(&i)
            ));
        }
        "inertia_full" => out.push_str(
            "# inertia = [Iu, Iv, Iw]  # principal moments about the COM along u, v, w (kg·m²), instead of inertia_full\n",
        ),
        _ => {}
    }
}
