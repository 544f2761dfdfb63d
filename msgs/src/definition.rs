//! The embedded `.msg`/`.srv` files: lookup, parsing, and the `ros2msg`
//! schema text that MCAP files carry (top-level definition, then every
//! dependency once, depth first, each after a line of 80 `=` and
//! `MSG: pkg/Type`, as rosbag2 writes it).

mod files {
    include!(concat!(env!("OUT_DIR"), "/definitions.rs"));
}

/// Primitive types of the ROS 2 interface language.
const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "float32",
    "float64", "string", "wstring",
];

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum DefinitionError {
    #[error("no interface definition for {0:?} in toddler_msgs")]
    Unknown(String),
    #[error("{type_name}: line {line}: cannot parse {text:?}")]
    Syntax {
        type_name: String,
        line: usize,
        text: String,
    },
}

/// One field of a message definition; `ty` is fully qualified (`pkg/Type`
/// for messages, with any array suffix kept); `line` is its line in the
/// definition (from 1), for errors.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    pub ty: String,
    pub name: String,
    pub line: usize,
}

/// One constant (`uint8 PHASE_END = 1`).
#[derive(Debug, Clone, PartialEq)]
pub struct Constant {
    pub ty: String,
    pub name: String,
    pub value: String,
}

/// Splits `pkg/msg/Type`, `pkg/Type` or `pkg/srv/Type_Request` into
/// (package, base name, part): part is `None` for a message, `Some(0)` for a
/// service request and `Some(1)` for its response.
fn split_name(type_name: &str) -> Option<(&str, &str, Option<usize>)> {
    let mut parts = type_name.split('/');
    let pkg = parts.next()?;
    let mut name = parts.next()?;
    if name == "msg" || name == "srv" {
        name = parts.next()?;
    }
    if parts.next().is_some() {
        return None;
    }
    for (suffix, part) in [("_Request", 0), ("_Response", 1)] {
        if let Some(base) = name.strip_suffix(suffix) {
            return Some((pkg, base, Some(part)));
        }
    }
    Some((pkg, name, None))
}

/// The raw text of a definition: a `.msg` file, or one half of a `.srv` file.
pub fn text(type_name: &str) -> Result<&'static str, DefinitionError> {
    let unknown = || DefinitionError::Unknown(type_name.to_string());
    let (pkg, name, part) = split_name(type_name).ok_or_else(unknown)?;
    let kind = if part.is_some() { "srv" } else { "msg" };
    let (.., file) = files::FILES
        .iter()
        .find(|(p, k, n, _)| *p == pkg && *k == kind && *n == name)
        .ok_or_else(unknown)?;
    Ok(match part {
        None => file,
        Some(i) => {
            let mut halves = file.splitn(2, "\n---");
            let request = halves.next().unwrap_or("");
            if i == 0 {
                request
            } else {
                halves.next().map(|r| r.trim_start_matches('\n')).unwrap_or("")
            }
        }
    })
}

/// Qualifies a field type relative to the package that declares it.
fn qualify(ty: &str, pkg: &str) -> String {
    let base_end = ty.find('[').unwrap_or(ty.len());
    let (base, suffix) = ty.split_at(base_end);
    // `string<=N` is a (bounded) primitive too.
    if PRIMITIVES.contains(&base.split("<=").next().unwrap_or(base)) || base.contains('/') {
        ty.to_string()
    } else if base == "Header" {
        format!("std_msgs/Header{suffix}")
    } else {
        format!("{pkg}/{base}{suffix}")
    }
}

/// Parses an embedded definition into its fields (in order) and constants.
pub fn parse(type_name: &str) -> Result<(Vec<Field>, Vec<Constant>), DefinitionError> {
    parse_text(type_name, text(type_name)?)
}

/// Parses the definition `text` of `type_name` (field types qualified
/// relative to its package).
pub fn parse_text(type_name: &str, text: &str) -> Result<(Vec<Field>, Vec<Constant>), DefinitionError> {
    let pkg = split_name(type_name).map(|(p, ..)| p).unwrap_or_default();
    let mut fields = Vec::new();
    let mut constants = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let syntax = || DefinitionError::Syntax {
            type_name: type_name.to_string(),
            line: i + 1,
            text: raw.to_string(),
        };
        let (ty, rest) = line.split_once(char::is_whitespace).ok_or_else(syntax)?;
        let rest = rest.trim();
        if let Some((name, value)) = rest.split_once('=') {
            constants.push(Constant {
                ty: ty.to_string(),
                name: name.trim().to_string(),
                value: value.trim().to_string(),
            });
        } else {
            let name = rest.split_whitespace().next().ok_or_else(syntax)?;
            fields.push(Field {
                ty: qualify(ty, pkg),
                name: name.to_string(),
                line: i + 1,
            });
        }
    }
    Ok((fields, constants))
}

/// The message types a definition refers to, depth first, each once.
fn dependencies(type_name: &str, out: &mut Vec<String>) -> Result<(), DefinitionError> {
    for field in parse(type_name)?.0 {
        let base = field.ty.split('[').next().unwrap_or("").to_string();
        if base.contains('/') && !out.contains(&base) {
            out.push(base.clone());
            dependencies(&base, out)?;
        }
    }
    Ok(())
}

/// The `ros2msg` schema text for an MCAP Schema record of `type_name`
/// (`pkg/msg/Type`).
pub fn schema_text(type_name: &str) -> Result<String, DefinitionError> {
    let mut out = text(type_name)?.trim_end().to_string();
    out.push('\n');
    let mut deps = Vec::new();
    dependencies(type_name, &mut deps)?;
    for dep in deps {
        out.push_str(&"=".repeat(80));
        out.push_str(&format!("\nMSG: {dep}\n"));
        out.push_str(text(&dep)?.trim_end());
        out.push('\n');
    }
    Ok(out)
}

/// Every embedded definition as `pkg/kind/Name`.
pub fn all() -> impl Iterator<Item = String> {
    files::FILES.iter().map(|(p, k, n, _)| format!("{p}/{k}/{n}"))
}
