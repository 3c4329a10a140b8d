//! `python/vantage/messages.py`: ctypes mirrors of every message, generated
//! from the same compiled layouts as docs/schemas.md, so a Python actor opens
//! the services under the same type names, sizes and alignments as Rust.
//! Each class also carries the layout Rust measured (`_layout_`), which the
//! Python side checks against what ctypes computes (`vantage.check_layouts`).

use crate::layout::MessageLayout;
use crate::{Direction, Stage, MAX_PLANS, MAX_STAGES, STATE_CAPACITY, STATE_LEN, TEXT_BYTES};

/// The array lengths named in field types.
const CONSTANTS: [(&str, usize); 5] = [
    ("MAX_STAGES", MAX_STAGES),
    ("STATE_LEN", STATE_LEN),
    ("STATE_CAPACITY", STATE_CAPACITY),
    ("MAX_PLANS", MAX_PLANS),
    ("TEXT_BYTES", TEXT_BYTES),
];

/// The ctypes expression of a Rust field type (`[f64; 3]` is `(ctypes.c_double * 3)`).
fn ctype(ty: &str) -> Result<String, String> {
    let ty = ty.trim();
    if let Some(inner) = ty.strip_prefix('[').and_then(|t| t.strip_suffix(']')) {
        let (elem, len) = inner
            .rsplit_once(';')
            .ok_or_else(|| format!("array type `{ty}` without a length"))?;
        let len = len.trim();
        let known = CONSTANTS.iter().any(|(name, _)| *name == len);
        if !known && len.parse::<usize>().is_err() {
            return Err(format!(
                "array length `{len}` is neither a number nor a known constant"
            ));
        }
        return Ok(format!("({} * {len})", ctype(elem)?));
    }
    Ok(match ty {
        "u8" => "ctypes.c_uint8".into(),
        "u32" => "ctypes.c_uint32".into(),
        "u64" => "ctypes.c_uint64".into(),
        "f32" => "ctypes.c_float".into(),
        "f64" => "ctypes.c_double".into(),
        // Another message struct (the caller checks that it is one).
        name if name.starts_with(|c: char| c.is_ascii_uppercase())
            && name.chars().all(|c| c.is_ascii_alphanumeric()) =>
        {
            name.to_string()
        }
        other => return Err(format!("no ctypes mirror for `{other}`")),
    })
}

/// The message structs a field type names (`[GraspPlan; MAX_PLANS]` names `GraspPlan`).
fn named_structs<'a>(m: &'a MessageLayout, all: &[MessageLayout]) -> Vec<&'a str> {
    m.fields
        .iter()
        .map(|f| {
            f.ty.trim_start_matches('[')
                .split([';', ']'])
                .next()
                .unwrap_or("")
        })
        .filter(|t| all.iter().any(|o| o.rust == *t))
        .collect()
}

/// The messages ordered so that each comes after the structs it contains.
fn in_dependency_order(messages: &[MessageLayout]) -> Result<Vec<&MessageLayout>, String> {
    let mut done: Vec<&MessageLayout> = Vec::new();
    while done.len() < messages.len() {
        let before = done.len();
        for m in messages {
            let ready = named_structs(m, messages)
                .iter()
                .all(|dep| done.iter().any(|d| d.rust == *dep));
            if ready && !done.iter().any(|d| d.rust == m.rust) {
                done.push(m);
            }
        }
        if done.len() == before {
            return Err("the message structs contain each other".into());
        }
    }
    Ok(done)
}

fn class(m: &MessageLayout) -> Result<String, String> {
    let mut text = format!(
        "\n\nclass {}(ctypes.Structure):\n    \"\"\"`{}`: {} bytes, align {} (docs/schemas.md).\"\"\"\n\n    _fields_ = [\n",
        m.rust, m.type_name, m.size, m.align
    );
    for f in &m.fields {
        text += &format!("        (\"{}\", {}),\n", f.name, ctype(f.ty)?);
    }
    text += "    ]\n    # What Rust measured: size, alignment, (field, offset, size).\n";
    text += &format!("    _layout_ = ({}, {}, (\n", m.size, m.align);
    for f in &m.fields {
        text += &format!("        (\"{}\", {}, {}),\n", f.name, f.offset, f.size);
    }
    text += &format!(
        "    ))\n\n    @staticmethod\n    def type_name() -> str:\n        \"\"\"The cross-language type name iceoryx2 matches.\"\"\"\n        return \"{}\"\n",
        m.type_name
    );
    Ok(text)
}

/// The module's text; an error names a field type that has no mirror.
pub fn python_module(messages: &[MessageLayout]) -> Result<String, String> {
    let mut text = String::from(
        "\"\"\"ctypes mirrors of vantage's messages.\n\n\
         Generated from the compiled Rust types by `schemas/src/python_mirror.rs`\n\
         (run `VANTAGE_BLESS=1 cargo test -p vantage-schemas layout` after a\n\
         change); do not edit. docs/schemas.md gives each field's meaning and unit.\n\
         \"\"\"\n\n# ruff: noqa: D101, D102\n\nimport ctypes\n\n",
    );
    for (name, value) in CONSTANTS {
        text += &format!("{name} = {value}\n");
    }
    text += "\n# Stage indices into `Tag.stamps_ns`.\n";
    for stage in Stage::ALL {
        text += &format!(
            "STAGE_{} = {}\n",
            stage.name().to_ascii_uppercase(),
            stage as usize
        );
    }
    let names: Vec<String> = Direction::ALL
        .iter()
        .map(|d| format!("\"{d:?}\""))
        .collect();
    text += &format!(
        "\n# Direction names by index (`DirectionReport.direction`).\nDIRECTIONS = ({})\n",
        names.join(", ")
    );
    let ordered = in_dependency_order(messages)?;
    for m in &ordered {
        text += &class(m)?;
    }
    let all: Vec<&str> = messages.iter().map(|m| m.rust).collect();
    text += &format!("\n\nMESSAGES = ({},)\n", all.join(", "));
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_types_become_ctypes_and_unknown_ones_are_named() {
        assert_eq!(
            ctype("[[f64; 3]; 2]").unwrap(),
            "((ctypes.c_double * 3) * 2)"
        );
        assert_eq!(
            ctype("[u64; MAX_STAGES]").unwrap(),
            "(ctypes.c_uint64 * MAX_STAGES)"
        );
        assert!(ctype("[u64; LEN]").unwrap_err().contains("LEN"));
        assert!(ctype("i16").is_err());
        assert!(ctype("Option<u8>").unwrap_err().contains("Option<u8>"));
    }

    #[test]
    fn every_struct_is_defined_before_a_struct_that_holds_it() {
        let text = python_module(&crate::layout::messages()).unwrap();
        let at = |s: &str| text.find(&format!("class {s}(")).unwrap();
        assert!(at("Pose") < at("CycleRequest"));
        assert!(at("Tag") < at("CycleRequest"));
        assert!(at("GraspPlan") < at("GraspReport"));
        assert!(at("CameraState") < at("FrameHeader"));
    }
}
