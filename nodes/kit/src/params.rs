//! Typed node parameters: declared in code with default, range and
//! description; set from `--params-file` and `-p`; validated once at start.
//!
//! A node's configuration is fixed for its whole run, so every problem is
//! reported before the node touches DDS: a wrong type, an out-of-range value,
//! an unknown name or a malformed YAML file stops the node with one line naming
//! the parameter (or file and line), the value and what is allowed.
//!
//! Precedence follows rcl: declared default, then each `--params-file` in
//! command-line order (inside a file, entries in document order), then each
//! `-p`. A file entry applies when its key matches the node's fully qualified
//! name: `/ns/node`, a bare `node` (meaning `/node`, as in rcl), or wildcards
//! `*` (within one name token) and `**` (any number of tokens), e.g. `/**`.
//!
//! Type rules: an integer is accepted where a double is declared (`-p
//! rate:=1` is the obvious thing to type); nothing else is converted.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use serde_yaml::Value;

use crate::KitError;
use crate::args::{ParamSource, RosArgs};

/// A parameter value, with the ROS 2 parameter types toddler uses.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    Bool(bool),
    Integer(i64),
    Double(f64),
    String(String),
    DoubleArray(Vec<f64>),
}

impl ParamValue {
    /// The ROS 2 type name, as `ros2 param describe` prints it.
    pub fn type_name(&self) -> &'static str {
        match self {
            ParamValue::Bool(_) => "bool",
            ParamValue::Integer(_) => "integer",
            ParamValue::Double(_) => "double",
            ParamValue::String(_) => "string",
            ParamValue::DoubleArray(_) => "double array",
        }
    }
}

impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamValue::Bool(b) => write!(f, "{b}"),
            ParamValue::Integer(i) => write!(f, "{i}"),
            ParamValue::Double(d) => write!(f, "{d:?}"),
            ParamValue::String(s) => write!(f, "{s:?}"),
            ParamValue::DoubleArray(v) => write!(f, "{v:?}"),
        }
    }
}

/// Inclusive allowed range of a numeric parameter (element-wise for arrays).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    Integer { min: i64, max: i64 },
    Double { min: f64, max: f64 },
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Range::Integer { min, max } => write!(f, "[{min}, {max}]"),
            Range::Double { min, max } => write!(f, "[{min:?}, {max:?}]"),
        }
    }
}

/// One declared parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamDecl {
    pub name: String,
    pub default: ParamValue,
    pub description: String,
    pub range: Option<Range>,
}

impl ParamDecl {
    fn new(name: &str, default: ParamValue, description: &str) -> Self {
        ParamDecl {
            name: name.to_owned(),
            default,
            description: description.to_owned(),
            range: None,
        }
    }
    pub fn bool(name: &str, default: bool, description: &str) -> Self {
        Self::new(name, ParamValue::Bool(default), description)
    }
    pub fn integer(name: &str, default: i64, description: &str) -> Self {
        Self::new(name, ParamValue::Integer(default), description)
    }
    pub fn double(name: &str, default: f64, description: &str) -> Self {
        Self::new(name, ParamValue::Double(default), description)
    }
    pub fn string(name: &str, default: &str, description: &str) -> Self {
        Self::new(name, ParamValue::String(default.to_owned()), description)
    }
    pub fn double_array(name: &str, default: &[f64], description: &str) -> Self {
        Self::new(name, ParamValue::DoubleArray(default.to_vec()), description)
    }
    /// Inclusive integer range.
    pub fn int_range(mut self, min: i64, max: i64) -> Self {
        self.range = Some(Range::Integer { min, max });
        self
    }
    /// Inclusive double range (also element-wise for a double array).
    pub fn range(mut self, min: f64, max: f64) -> Self {
        self.range = Some(Range::Double { min, max });
        self
    }

    /// Converts a YAML value to this parameter's type and checks the range.
    fn accept(&self, value: &Value, origin: &Origin) -> Result<ParamValue, KitError> {
        let shown = show_yaml(value);
        // YAML reads an unquoted 0.05 or true as a number or a bool.
        let quote_it = match (&self.default, value, origin) {
            (ParamValue::String(_), Value::Number(_) | Value::Bool(_), Origin::CommandLine) => {
                format!(" (quote it to give it as a string: -p '{}:=\"{shown}\"')", self.name)
            }
            (ParamValue::String(_), Value::Number(_) | Value::Bool(_), _) => {
                format!(" (quote it to give it as a string: {}: \"{shown}\")", self.name)
            }
            _ => String::new(),
        };
        let wrong_type = || {
            KitError::Param(format!(
                "parameter '{}' = {shown} ({origin}) has the wrong type: expected {}{quote_it}",
                self.name,
                self.default.type_name()
            ))
        };
        // A number beyond i64 is an integer all the same: say so, not "wrong type".
        let int_of = |e: &Value| match e {
            Value::Number(n) if n.is_u64() && n.as_i64().is_none() => Err(KitError::Param(format!(
                "parameter '{}' = {shown} ({origin}) is out of range: an integer parameter holds at most {}",
                self.name,
                i64::MAX
            ))),
            _ => e.as_i64().ok_or_else(wrong_type),
        };
        let v = match (&self.default, value) {
            (ParamValue::Bool(_), Value::Bool(b)) => ParamValue::Bool(*b),
            // rcl's YAML parser also reads these plain scalars as bools.
            (ParamValue::Bool(_), Value::String(s)) => match s.as_str() {
                "y" | "Y" | "yes" | "Yes" | "YES" | "on" | "On" | "ON" => ParamValue::Bool(true),
                "n" | "N" | "no" | "No" | "NO" | "off" | "Off" | "OFF" => ParamValue::Bool(false),
                _ => return Err(wrong_type()),
            },
            (ParamValue::Integer(_), Value::Number(_)) => ParamValue::Integer(int_of(value)?),
            (ParamValue::Double(_), Value::Number(n)) => ParamValue::Double(n.as_f64().ok_or_else(wrong_type)?),
            (ParamValue::String(_), Value::String(s)) => ParamValue::String(s.clone()),
            (ParamValue::DoubleArray(_), Value::Sequence(s)) => {
                let elem = |e: &Value| if e.is_number() { e.as_f64() } else { None };
                ParamValue::DoubleArray(
                    s.iter()
                        .map(|e| elem(e).ok_or_else(wrong_type))
                        .collect::<Result<_, _>>()?,
                )
            }
            _ => return Err(wrong_type()),
        };
        self.check_range(&v, origin)?;
        Ok(v)
    }

    fn check_range(&self, v: &ParamValue, origin: &Origin) -> Result<(), KitError> {
        let Some(range) = self.range else { return Ok(()) };
        let ok = match (range, v) {
            (Range::Integer { min, max }, ParamValue::Integer(i)) => (min..=max).contains(i),
            (Range::Double { min, max }, ParamValue::Double(d)) => (min..=max).contains(d),
            (Range::Double { min, max }, ParamValue::DoubleArray(a)) => a.iter().all(|d| (min..=max).contains(d)),
            _ => true,
        };
        if ok {
            Ok(())
        } else {
            Err(KitError::Param(format!(
                "parameter '{}' = {v} ({origin}) is out of range: allowed {range}",
                self.name
            )))
        }
    }
}

/// Where a value came from, for error messages.
#[derive(Clone, Debug, PartialEq)]
pub enum Origin {
    Default,
    /// A params file, and the line of the parameter's key where the file
    /// has that key once.
    File(PathBuf, Option<usize>),
    CommandLine,
}

impl fmt::Display for Origin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Origin::Default => write!(f, "declared default"),
            Origin::File(p, None) => write!(f, "from --params-file {}", p.display()),
            Origin::File(p, Some(line)) => write!(f, "from --params-file {} line {line}", p.display()),
            Origin::CommandLine => write!(f, "from -p"),
        }
    }
}

/// The validated parameters of one node, in declaration order.
#[derive(Clone, Debug)]
pub struct Params {
    decls: Vec<ParamDecl>,
    values: BTreeMap<String, (ParamValue, Origin)>,
    /// Arguments a forced value overrode ([`RosArgs::force`]), one line each.
    ignored: Vec<String>,
}

impl Params {
    /// Applies defaults, params files and `-p` overrides for node `node_fqn`
    /// (e.g. `/nao/sim`) and validates every value.
    pub fn resolve(decls: Vec<ParamDecl>, node_fqn: &str, args: &RosArgs) -> Result<Params, KitError> {
        let mut values = BTreeMap::new();
        for d in &decls {
            d.check_range(&d.default, &Origin::Default)?;
            if values
                .insert(d.name.clone(), (d.default.clone(), Origin::Default))
                .is_some()
            {
                return Err(KitError::Param(format!("parameter '{}' is declared twice", d.name)));
            }
        }
        let mut params = Params {
            decls,
            values,
            ignored: Vec::new(),
        };
        // rcl reads `-p` and params files, in command-line order, into one
        // store of node sections, each kept where its key first appeared and
        // each name overwritten in place; rclcpp then applies the sections
        // that match the node in that order. So `--params-file f -p seed:=3`
        // gives 3 and `-p seed:=3 --params-file f` gives f's `/**` seed.
        struct Set {
            value: Value,
            origin: Origin,
            /// From a wildcard section (`/**:`, `/run7/*:`), which speaks to
            /// several nodes: a name this node does not declare is another
            /// node's, as in rclcpp. A section whose last token names this
            /// node (`learner:`, `/**/learner:`) and `-p` must not hold one.
            lenient: bool,
        }
        let mut sections: Vec<(String, Vec<(String, Set)>)> = Vec::new();
        // Keys compare as written, as in rcl (`learner` and `/learner` are
        // two sections).
        let mut put = |key: &str, name: String, set: Set| {
            let i = match sections.iter().position(|(k, _)| k == key) {
                Some(i) => i,
                None => {
                    sections.push((key.to_owned(), Vec::new()));
                    sections.len() - 1
                }
            };
            let names = &mut sections[i].1;
            match names.iter_mut().find(|(n, _)| *n == name) {
                Some((_, old)) => *old = set,
                None => names.push((name, set)),
            }
        };
        for source in &args.params {
            match source {
                ParamSource::File(file) => {
                    for p in read_params_file(file, node_fqn)? {
                        let set = Set {
                            value: p.value,
                            origin: Origin::File(file.clone(), p.line),
                            lenient: p.wildcard,
                        };
                        put(&p.section, p.name, set);
                    }
                }
                ParamSource::Param { node, name, value } => {
                    let key = node.as_deref().unwrap_or("/**");
                    if node_matches(key, node_fqn) {
                        let set = Set {
                            value: value.clone(),
                            origin: Origin::CommandLine,
                            lenient: false,
                        };
                        put(key, name.clone(), set);
                    }
                }
            }
        }
        for (_, names) in sections {
            for (name, set) in names {
                // rclcpp's own (`qos_overrides.*`) are read by rclcpp, not
                // declared by the node.
                if (set.lenient || is_rclcpp_own(&name)) && !params.decls.iter().any(|d| d.name == name) {
                    continue;
                }
                params.set(&name, &set.value, set.origin)?;
            }
        }
        for (name, value, why) in &args.forced {
            let before = params.values.get(name).cloned();
            params.set(name, value, Origin::Default)?;
            if let Some((old, origin)) = before
                && origin != Origin::Default
                && params.values.get(name).is_some_and(|(new, _)| *new != old)
            {
                params
                    .ignored
                    .push(format!("parameter '{name}' = {old} ({origin}) is ignored: {why}"));
            }
        }
        Ok(params)
    }

    fn set(&mut self, name: &str, value: &Value, origin: Origin) -> Result<(), KitError> {
        let Some(decl) = self.decls.iter().find(|d| d.name == name) else {
            let known: Vec<&str> = self.decls.iter().map(|d| d.name.as_str()).collect();
            return Err(KitError::Param(format!(
                "unknown parameter '{name}' = {} ({origin}){}; declared: {}",
                show_yaml(value),
                did_you_mean(name, known.iter().copied()),
                known.join(", ")
            )));
        };
        let v = decl.accept(value, &origin)?;
        self.values.insert(name.to_owned(), (v, origin));
        Ok(())
    }

    /// A refusal of a parameter's value that its declaration cannot express
    /// (a combination, a file to read), naming where the value came from as
    /// the declaration's own refusals do.
    pub fn refuse(&self, name: &str, why: impl fmt::Display) -> KitError {
        let origin = self.values.get(name).map_or(&Origin::Default, |(_, o)| o);
        KitError::Param(format!("parameter '{name}' ({origin}): {why}"))
    }

    /// Arguments that a value the node forces overrode, one line each.
    pub fn ignored(&self) -> &[String] {
        &self.ignored
    }

    /// Declarations, in declaration order.
    pub fn decls(&self) -> &[ParamDecl] {
        &self.decls
    }

    /// The value of a declared parameter. Panics on an undeclared name: that
    /// is a bug in the node, not a user error.
    pub fn get(&self, name: &str) -> &ParamValue {
        match self.values.get(name) {
            Some((v, _)) => v,
            None => panic!("parameter '{name}' was never declared"),
        }
    }

    pub fn bool(&self, name: &str) -> bool {
        match self.get(name) {
            ParamValue::Bool(b) => *b,
            other => panic!("parameter '{name}' is {}, not bool", other.type_name()),
        }
    }
    pub fn integer(&self, name: &str) -> i64 {
        match self.get(name) {
            ParamValue::Integer(i) => *i,
            other => panic!("parameter '{name}' is {}, not integer", other.type_name()),
        }
    }
    pub fn double(&self, name: &str) -> f64 {
        match self.get(name) {
            ParamValue::Double(d) => *d,
            other => panic!("parameter '{name}' is {}, not double", other.type_name()),
        }
    }
    pub fn string(&self, name: &str) -> &str {
        match self.get(name) {
            ParamValue::String(s) => s,
            other => panic!("parameter '{name}' is {}, not string", other.type_name()),
        }
    }
    pub fn double_array(&self, name: &str) -> &[f64] {
        match self.get(name) {
            ParamValue::DoubleArray(v) => v,
            other => panic!("parameter '{name}' is {}, not double array", other.type_name()),
        }
    }
}

/// `, did you mean 'x'?` for the declared name closest to a misspelt one
/// (at most two edits away, a swap of two letters counting as one), or "".
fn did_you_mean<'a>(name: &str, known: impl Iterator<Item = &'a str>) -> String {
    known
        .map(|k| (strsim::damerau_levenshtein(name, k), k))
        .filter(|(d, _)| *d <= 2)
        .min()
        .map(|(_, k)| format!(", did you mean '{k}'?"))
        .unwrap_or_default()
}

/// Parameters every rclcpp node declares, which a params file shared with
/// other ROS 2 nodes may set for all (`/**:`); these nodes have none of them.
fn is_rclcpp_own(name: &str) -> bool {
    name == "start_type_description_service" || name.starts_with("qos_overrides.")
}

/// What `files` set that reaches none of `nodes` (each a fully qualified
/// name and the names it declares), one line each: a section whose node key
/// matches none of them (`lerner:`, `/run8/**:` in a run under `/run7`), and
/// a name in a wildcard section (`/**:`, `/run7/*:`) that no node the section
/// reaches declares. Each node ignores both, as in rclcpp, so a misspelt
/// node key or name would change nothing, silently; a node's own section
/// refuses unknown names already (`Params::resolve`).
pub fn unused_in_params_files(files: &[PathBuf], nodes: &[(String, Vec<String>)]) -> Result<Vec<String>, KitError> {
    /// Where a name is, the nodes it reaches, whether one declares it.
    #[derive(Default)]
    struct Reach<'a> {
        line: Option<usize>,
        nodes: Vec<&'a str>,
        declared: bool,
        /// The names those nodes declare.
        known: Vec<&'a str>,
    }
    let all: Vec<&str> = nodes.iter().map(|(fqn, _)| fqn.as_str()).collect();
    let mut out = Vec::new();
    let mut seen: BTreeMap<(PathBuf, String, String), Reach> = BTreeMap::new();
    for file in files {
        for (section, line) in read_sections(file)? {
            if !all.iter().any(|fqn| node_matches(&section, fqn)) {
                out.push(format!(
                    "section '{section}' ({}) reaches none of the run's nodes: {}",
                    Origin::File(file.clone(), line),
                    all.join(", ")
                ));
            }
        }
        for (fqn, declared) in nodes {
            for p in read_params_file(file, fqn)?
                .into_iter()
                .filter(|p| p.wildcard && !is_rclcpp_own(&p.name))
            {
                let e = seen.entry((file.clone(), p.section, p.name.clone())).or_default();
                e.line = p.line;
                e.nodes.push(fqn);
                e.declared |= declared.contains(&p.name);
                e.known.extend(declared.iter().map(String::as_str));
            }
        }
    }
    out.extend(
        seen.into_iter()
            .filter(|(_, r)| !r.declared)
            .map(|((file, section, name), r)| {
                // A real name of a node the section misses, or a misspelt one.
                let owners: Vec<&str> = nodes
                    .iter()
                    .filter(|(_, declared)| declared.contains(&name))
                    .map(|(fqn, _)| fqn.as_str())
                    .collect();
                let hint = if owners.is_empty() {
                    did_you_mean(&name, r.known.iter().copied())
                } else {
                    format!(
                        "; it is a parameter of {}, which the section does not reach",
                        owners.join(", ")
                    )
                };
                format!(
                    "'{name}' ({}, section '{section}') is a parameter of none of the nodes it reaches ({}){hint}",
                    Origin::File(file, r.line),
                    r.nodes.join(", "),
                )
            }),
    );
    Ok(out)
}

/// A value as one line of YAML flow style, as it would be written after `-p`.
fn show_yaml(v: &Value) -> String {
    let join = |items: Vec<String>| items.join(", ");
    match v {
        Value::String(s) => format!("{s:?}"),
        Value::Null => "null".to_owned(),
        Value::Sequence(items) => format!("[{}]", join(items.iter().map(show_yaml).collect())),
        Value::Mapping(m) => format!(
            "{{{}}}",
            join(
                m.iter()
                    .map(|(k, v)| format!("{}: {}", show_yaml(k), show_yaml(v)))
                    .collect()
            )
        ),
        other => serde_yaml::to_string(other)
            .map(|s| s.trim().replace('\n', " "))
            .unwrap_or_default(),
    }
}

/// One parameter a params file sets for a node.
struct FileParam {
    /// The node key of its section (`/**`, `learner`).
    section: String,
    name: String,
    value: Value,
    /// From a wildcard section (another node's name is not an error).
    wildcard: bool,
    /// The line of its key, if the file has that key once.
    line: Option<usize>,
}

/// The node keys of a params file's sections, in document order.
fn read_sections(path: &Path) -> Result<Vec<(String, Option<usize>)>, KitError> {
    let (text, nodes) = read_document(path)?;
    let sections = sections(&nodes).map_err(|msg| KitError::Param(format!("params file {}: {msg}", path.display())))?;
    Ok(sections
        .into_iter()
        .map(|(key, _)| {
            // The line of its last level's key, where the file has it once.
            let line = key_line(&text, key.rsplit('/').next().filter(|l| !l.is_empty()).unwrap_or(&key))
                .or_else(|| key_line(&text, &key));
            (key, line)
        })
        .collect())
}

/// The sections of a params file, in document order: each node key with its
/// `ros__parameters` value. Namespace levels are joined as rcl joins them
/// (`run7: {learner: {ros__parameters: ...}}` is the section `run7/learner`).
fn sections(nodes: &serde_yaml::Mapping) -> Result<Vec<(String, &Value)>, String> {
    fn section<'a>(key: String, body: &'a Value, out: &mut Vec<(String, &'a Value)>) -> Result<(), String> {
        let missing = || format!("node '{key}' has no `ros__parameters:` mapping");
        let Value::Mapping(body) = body else {
            return Err(missing());
        };
        if body.is_empty() {
            return Err(missing());
        }
        for (k, v) in body {
            match (k.as_str(), v) {
                (Some("ros__parameters"), _) => out.push((key.clone(), v)),
                // Joined as rcl joins them, slashes kept (`/a: /b:` is
                // `/a//b`, which matches no node).
                (Some(level), Value::Mapping(_)) => section(format!("{key}/{level}"), v, out)?,
                (Some(name), _) if body.contains_key("ros__parameters") => {
                    return Err(format!(
                        "'{name}' of node '{key}' is outside its `ros__parameters:` mapping"
                    ));
                }
                _ => return Err(missing()),
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    for (key, body) in nodes {
        let Some(key) = key.as_str() else {
            return Err(format!("node key {} is not a string", show_yaml(key)));
        };
        section(key.to_owned(), body, &mut out)?;
    }
    Ok(out)
}

/// A params file's text and its top-level mapping (node key → section).
fn read_document(path: &Path) -> Result<(String, serde_yaml::Mapping), KitError> {
    let err = |msg: String| KitError::Param(format!("params file {}: {msg}", path.display()));
    let text = std::fs::read_to_string(path).map_err(|e| err(format!("cannot read: {e}")))?;
    let doc: Value = serde_yaml::from_str(&text).map_err(|e| match e.location() {
        Some(l) => err(format!(
            "line {} column {}: {}",
            l.line(),
            l.column(),
            first_line(&e.to_string())
        )),
        None => err(first_line(&e.to_string())),
    })?;
    let Value::Mapping(nodes) = doc else {
        return Err(err("expected a mapping of node names to `ros__parameters:`".to_owned()));
    };
    Ok((text, nodes))
}

/// Reads one `node: ros__parameters: {...}` file: the flattened parameters
/// of the sections whose node key matches `node_fqn`, in document order.
fn read_params_file(path: &Path, node_fqn: &str) -> Result<Vec<FileParam>, KitError> {
    let err = |msg: String| KitError::Param(format!("params file {}: {msg}", path.display()));
    let (text, nodes) = read_document(path)?;
    let mut out = Vec::new();
    for (key, params) in sections(&nodes).map_err(err)? {
        if !node_matches(&key, node_fqn) {
            continue;
        }
        let Value::Mapping(params) = params else {
            return Err(err(format!("'{key}: ros__parameters' is not a mapping")));
        };
        let mut entries = Vec::new();
        flatten("", params, &mut entries).map_err(err)?;
        let wildcard = key.rsplit('/').next().is_some_and(|node| node.contains('*'));
        out.extend(entries.into_iter().map(|(name, value)| FileParam {
            section: key.clone(),
            line: key_line(&text, name.rsplit('.').next().unwrap_or(&name)),
            name,
            value,
            wildcard,
        }));
    }
    Ok(out)
}

/// The line (from 1) of mapping key `key` in YAML `text`, if exactly one
/// line holds it (serde_yaml's values carry no positions): a key at the
/// start of a line (block style, after any `- `) or after a flow mapping's
/// `{` or `,`, outside quoted scalars, block scalars' text and comments.
fn key_line(text: &str, key: &str) -> Option<usize> {
    let keys = [key.to_string(), format!("'{key}'"), format!("\"{key}\"")];
    // The indentation of the line whose block scalar (`key: |`) is open: the
    // lines below it that are blank or indented deeper are its text.
    let mut block: Option<usize> = None;
    let mut lines = text.lines().enumerate().filter(|(_, l)| {
        let indent = l.len() - l.trim_start_matches(' ').len();
        if block.is_some_and(|b| l.trim().is_empty() || indent > b) {
            return false;
        }
        block = opens_block_scalar(l).then_some(indent);
        holds_key(l, &keys)
    });
    match (lines.next(), lines.next()) {
        (Some((i, _)), None) => Some(i + 1),
        _ => None,
    }
}

/// Whether `line` ends in a block scalar's header (`key: |`, `- >-`,
/// `key: |2  # note`).
fn opens_block_scalar(line: &str) -> bool {
    let code = line.split(" #").next().unwrap_or(line).trim_end();
    let head = code.trim_end_matches(|c: char| c == '-' || c == '+' || c.is_ascii_digit());
    head.strip_suffix(['|', '>']).is_some_and(|before| {
        let before = before.trim_end();
        before.ends_with(':') || before.ends_with('-')
    })
}

/// Whether one of `keys` (spellings of one key) starts a mapping entry on `line`.
fn holds_key(line: &str, keys: &[String]) -> bool {
    let mut quote: Option<char> = None;
    let mut escaped = false;
    // The last character before this one outside quotes and white space.
    let mut prev: Option<char> = None;
    for (at, c) in line.char_indices() {
        if let Some(q) = quote {
            if escaped {
                escaped = false;
            } else if q == '"' && c == '\\' {
                escaped = true;
            } else if c == q {
                quote = None;
                prev = Some(c);
            }
            continue;
        }
        let after_space = line[..at].chars().last().is_none_or(char::is_whitespace);
        if c == '#' && after_space {
            return false;
        }
        let opens = match prev {
            None | Some('{' | ',') => true,
            Some('-') => after_space,
            Some(_) => false,
        };
        if opens
            && keys.iter().any(|k| {
                line[at..]
                    .strip_prefix(k.as_str())
                    .is_some_and(|rest| rest.trim_start().starts_with(':'))
            })
        {
            return true;
        }
        // A quote opens a scalar only where one starts (not in `o'brien`).
        if (c == '"' || c == '\'') && matches!(prev, None | Some(':' | ',' | '{' | '[' | '-' | '?')) {
            quote = Some(c);
        }
        if !c.is_whitespace() {
            prev = Some(c);
        }
    }
    false
}

fn first_line(s: &str) -> String {
    s.lines().next().unwrap_or_default().to_owned()
}

/// Nested mappings become dotted names, as in rcl (`a: {b: 1}` is `a.b`).
fn flatten(prefix: &str, m: &serde_yaml::Mapping, out: &mut Vec<(String, Value)>) -> Result<(), String> {
    for (k, v) in m {
        let k = match k {
            Value::String(s) => s.clone(),
            other => return Err(format!("parameter name {} is not a string", show_yaml(other))),
        };
        let name = if prefix.is_empty() { k } else { format!("{prefix}.{k}") };
        match v {
            Value::Mapping(inner) => flatten(&name, inner, out)?,
            other => out.push((name, other.clone())),
        }
    }
    Ok(())
}

/// rclcpp's node-key matching (`parameter_map_from`): a key without a
/// leading `/` gets one, each `/*` becomes `(/\w+)` (so `/**` is any number
/// of tokens, `/*` one), and the result, as a regular expression, must match
/// the whole fully qualified name. So `*` is a wildcard only after a `/`:
/// `/run7/*` and `/*_indicator` reach `/run7/learner` and
/// `/stability_indicator`, `/stability_*` reaches nothing.
fn node_matches(key: &str, fqn: &str) -> bool {
    let key = if key.starts_with('/') {
        key.to_owned()
    } else {
        format!("/{key}")
    };
    let pattern = format!("^(?:{})$", key.replace("/*", r"(/\w+)"));
    regex::Regex::new(&pattern).is_ok_and(|re| re.is_match(fqn))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn decls() -> Vec<ParamDecl> {
        vec![
            ParamDecl::integer("seed", 1, "random seed").int_range(0, 1000),
            ParamDecl::double("rate", 0.5, "learning rate").range(0.0, 1.0),
            ParamDecl::bool("use_sim_time", false, "sim time"),
            ParamDecl::string("run_id", "", "run id"),
            ParamDecl::double_array("theta", &[0.0, 0.0], "policy").range(-10.0, 10.0),
            ParamDecl::double("cpg.omega", 1.0, "nested"),
        ]
    }

    fn file(text: &str) -> tempfile::NamedTempFile {
        let mut f = tempfile::NamedTempFile::new().unwrap();
        f.write_all(text.as_bytes()).unwrap();
        f
    }

    fn resolve(args: &[&str]) -> Result<Params, KitError> {
        Params::resolve(decls(), "/nao/learner", &RosArgs::parse(args.iter().copied()).unwrap())
    }

    /// The path of a params file holding `text`, and the error of resolving
    /// with it.
    fn file_error(text: &str) -> (String, String) {
        let f = file(text);
        let path = f.path().to_str().unwrap().to_owned();
        let e = resolve(&["--ros-args", "--params-file", &path])
            .unwrap_err()
            .to_string();
        (path, e)
    }

    #[test]
    fn defaults_files_and_overrides_in_rcl_order() {
        let f = file(
            "/**:\n  ros__parameters:\n    seed: 5\n    use_sim_time: true\n\
             /nao/learner:\n  ros__parameters:\n    rate: 1\n    cpg:\n      omega: 2.5\n    theta: [1, 2.5]\n\
             /other/node:\n  ros__parameters:\n    bogus: 1\n\
             /nao/*:\n  ros__parameters:\n    other_nodes_param: 1\n",
        );
        let path = f.path().to_str().unwrap();
        let p = resolve(&["--ros-args", "--params-file", path, "-p", "seed:=9"]).unwrap();
        assert_eq!(p.integer("seed"), 9);
        assert_eq!(p.double("rate"), 1.0);
        assert!(p.bool("use_sim_time"));
        assert_eq!(p.double("cpg.omega"), 2.5);
        assert_eq!(p.double_array("theta"), &[1.0, 2.5]);
        assert_eq!(p.string("run_id"), "");
        // A wildcard section's value is checked where the node declares it.
        let f = file("/**:\n  ros__parameters:\n    rate: 7\n");
        let e = resolve(&["--ros-args", "--params-file", f.path().to_str().unwrap()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("'rate'") && e.contains("[0.0, 1.0]"), "{e}");
        // The node's own section must not hold a name the node does not
        // declare, also when the namespace part is a wildcard (`learn.sh`
        // writes `/**/learner:`).
        for key in ["/nao/learner", "/**/learner", "/*/learner"] {
            let f = file(&format!("{key}:\n  ros__parameters:\n    sede: 1\n"));
            let e = resolve(&["--ros-args", "--params-file", f.path().to_str().unwrap()])
                .unwrap_err()
                .to_string();
            assert!(e.contains("unknown parameter 'sede'"), "{key}: {e}");
        }
    }

    #[test]
    fn one_line_errors_name_parameter_value_and_range() {
        let err = |arg: &str| {
            let e = resolve(&["--ros-args", "-p", arg]).unwrap_err().to_string();
            assert!(!e.contains('\n'), "{arg}: not one line: {e}");
            e
        };
        let e = err("rate:=5.0");
        assert!(
            e.contains("'rate'") && e.contains("5.0") && e.contains("[0.0, 1.0]"),
            "{e}"
        );
        let e = err("seed:=abc");
        assert!(
            e.contains("'seed'") && e.contains("\"abc\"") && e.contains("expected integer"),
            "{e}"
        );
        // Beyond i64 it is still an integer, only too large.
        let e = err("seed:=9223372036854775808");
        assert!(
            e.contains("'seed'") && e.contains("out of range") && e.contains("9223372036854775807"),
            "{e}"
        );
        let e = err("sede:=3");
        assert!(
            e.contains("unknown parameter 'sede' = 3 (from -p), did you mean 'seed'?; declared: "),
            "{e}"
        );
        assert!(!err("colour:=1").contains("did you mean"));
        let e = err("theta:=[1, 20]");
        assert!(e.contains("'theta'") && e.contains("[-10.0, 10.0]"), "{e}");
        // An array is shown as it was written, not as block YAML ("- 1 - x").
        let e = err("theta:=[1, x]");
        assert!(
            e.contains("= [1, \"x\"] (from -p)") && e.contains("expected double array"),
            "{e}"
        );
        let e = err("theta:={a: [1]}");
        assert!(e.contains("= {\"a\": [1]} (from -p)"), "{e}");
        // A number or a bool given for a string says how to quote it.
        let e = err("run_id:=0.05");
        assert!(
            e.contains("expected string (quote it to give it as a string: -p 'run_id:=\"0.05\"')"),
            "{e}"
        );
        let e = err("run_id:=true");
        assert!(e.contains("-p 'run_id:=\"true\"'"), "{e}");
        // In a file, as YAML.
        let (_, e) = file_error("/**:\n  ros__parameters:\n    run_id: 0.05\n");
        assert!(e.contains("(quote it to give it as a string: run_id: \"0.05\")"), "{e}");
        assert!(!err("seed:=abc").contains("quote it"));
    }

    #[test]
    fn wildcard_names_no_node_declares_are_found() {
        let f = file(
            "/**:\n  ros__parameters:\n    seed: 5\n    sede: 6\n    qos_overrides:\n      /tf:\n        depth: 5\n\
             /**/learner:\n  ros__parameters:\n    rate: 0.1\n\
             /*visor:\n  ros__parameters:\n    rate: 0.2\n\
             /other/**:\n  ros__parameters:\n    nobody: 1\n",
        );
        let nodes = [
            ("/learner".to_string(), vec!["seed".to_string(), "rate".to_string()]),
            ("/supervisor".to_string(), vec!["seed".to_string()]),
        ];
        let found = unused_in_params_files(&[f.path().to_path_buf()], &nodes).unwrap();
        // seed is declared, qos_overrides is rclcpp's, rate is in a node's own
        // section; /*visor reaches only /supervisor, which has no rate.
        let path = f.path().display();
        assert_eq!(
            found,
            [
                format!(
                    "section '/other/**' (from --params-file {path} line 14) reaches none of the run's nodes: /learner, \
                     /supervisor"
                ),
                format!(
                    "'sede' (from --params-file {path} line 4, section '/**') is a parameter of none of the nodes it \
                     reaches (/learner, /supervisor), did you mean 'seed'?"
                ),
                format!(
                    "'rate' (from --params-file {path}, section '/*visor') is a parameter of none of the nodes it reaches \
                     (/supervisor); it is a parameter of /learner, which the section does not reach"
                ),
            ]
        );
    }

    /// A bad value in a file is reported at its key's line when the file has
    /// that key once; without a line when it has it in several sections.
    #[test]
    fn a_bad_value_in_a_file_names_its_line() {
        let (path, e) =
            file_error("# run\n/**:\n  ros__parameters:\n    seed: 5\n    cpg:\n      omega: 1\n    rate: 7\n");
        assert!(e.contains(&format!("{path} line 7")) && e.contains("'rate'"), "{e}");
        let (path, e) =
            file_error("/**:\n  ros__parameters:\n    rate: 0.5\n/nao/learner:\n  ros__parameters:\n    rate: 7\n");
        assert!(e.contains(&path) && !e.contains(" line "), "{e}");
    }

    /// Text in a block scalar that reads as the key is no key: the key's
    /// line is found after the scalar (blank lines in it included) and before
    /// one whose header carries a comment.
    #[test]
    fn a_key_inside_a_block_scalar_is_no_key() {
        let (path, e) =
            file_error("/**:\n  ros__parameters:\n    run_id: >-\n      rate: 3\n\n      rate: 4\n    rate: 7\n");
        assert!(e.contains(&format!("{path} line 7")) && e.contains("'rate'"), "{e}");
        let (path, e) = file_error("/**:\n  ros__parameters:\n    rate: 7\n    run_id: |  # text\n      rate: 3\n");
        assert!(e.contains(&format!("{path} line 3")) && e.contains("'rate'"), "{e}");
    }

    /// A node's own refusal of a value its declaration accepts names where
    /// the value came from, as a declaration's refusal does.
    #[test]
    fn a_nodes_refusal_names_the_values_origin() {
        let f = file("/nao/learner:\n  ros__parameters:\n    run_id: a/b\n");
        let path = f.path().to_str().unwrap();
        let p = resolve(&["--ros-args", "--params-file", path, "-p", "seed:=3"]).unwrap();
        let e = p.refuse("run_id", "not a plain name").to_string();
        assert_eq!(
            e,
            format!("parameter 'run_id' (from --params-file {path} line 3): not a plain name")
        );
        assert_eq!(p.refuse("seed", "odd").to_string(), "parameter 'seed' (from -p): odd");
        assert_eq!(
            p.refuse("rate", "odd").to_string(),
            "parameter 'rate' (declared default): odd"
        );
    }

    /// Flow style too: a key after a flow mapping's `{` or `,`; not in a
    /// comment, and not a value that reads as the key.
    #[test]
    fn a_bad_value_in_flow_style_names_its_line() {
        let (path, e) = file_error("# rate: old\n/**:\n  ros__parameters: {seed: 5, run_id: rate,\n    rate: 7}\n");
        assert!(e.contains(&format!("{path} line 4")) && e.contains("'rate'"), "{e}");
        // A key inside a quoted value is no key, nor a '#' inside one a
        // comment; an apostrophe inside a plain value opens no quote.
        let (path, e) = file_error("/**:\n  ros__parameters: {run_id: \"{rate: x} #1\", seed: 5,\n    rate: 7}\n");
        assert!(e.contains(&format!("{path} line 3")) && e.contains("'rate'"), "{e}");
        let (path, e) = file_error("/**:\n  ros__parameters: {run_id: o'brien, rate: 7}\n");
        assert!(e.contains(&format!("{path} line 2")) && e.contains("'rate'"), "{e}");
        let (path, e) = file_error("/nao/learner: {ros__parameters: {theta: [1, 2], seed: 5000}}\n");
        assert!(e.contains(&format!("{path} line 1")) && e.contains("'seed'"), "{e}");
    }

    #[test]
    fn malformed_file_names_file_and_line() {
        let (path, e) = file_error("/**:\n  ros__parameters:\n    seed: [1, 2\n    rate: 0.1\n");
        assert!(e.contains(&path) && e.contains("line"), "{e}");
        assert!(!e.contains('\n'), "{e}");
        let f = file("learner:\n  seed: 1\n");
        let e = resolve(&["--ros-args", "--params-file", f.path().to_str().unwrap()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("ros__parameters"), "{e}");
        let e = resolve(&["--ros-args", "--params-file", "/nonexistent.yaml"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent.yaml") && e.contains("cannot read"), "{e}");
    }

    #[test]
    fn bools_take_rcl_spellings() {
        for (raw, want) in [
            ("yes", true),
            ("On", true),
            ("y", true),
            ("NO", false),
            ("off", false),
            ("False", false),
        ] {
            let p = resolve(&["--ros-args", "-p", &format!("use_sim_time:={raw}")]).unwrap();
            assert_eq!(p.bool("use_sim_time"), want, "{raw}");
        }
        assert!(resolve(&["--ros-args", "-p", "use_sim_time:=maybe"]).is_err());
    }

    #[test]
    fn params_files_and_dash_p_apply_in_command_line_order_as_in_rcl() {
        let f = file("/**:\n  ros__parameters:\n    rate: 0.5\n");
        let path = f.path().to_str().unwrap();
        let rate = |args: &[&str]| resolve(args).unwrap().double("rate");
        assert_eq!(rate(&["--ros-args", "-p", "rate:=0.25", "--params-file", path]), 0.5);
        assert_eq!(rate(&["--ros-args", "--params-file", path, "-p", "rate:=0.25"]), 0.25);
        // A node prefix is a section key: it must name the node fully.
        assert_eq!(rate(&["--ros-args", "-p", "/nao/learner:rate:=0.75"]), 0.75);
        assert_eq!(rate(&["--ros-args", "-p", "/**/learner:rate:=0.75"]), 0.75);
        assert_eq!(
            rate(&["--ros-args", "-p", "learner:rate:=0.75"]),
            0.5,
            "/learner is not /nao/learner"
        );
        // rcl keeps each section where its key first appeared: the node's
        // own section, read after `/**`, wins over a later `-p` (in `/**`).
        let own = file("/**:\n  ros__parameters:\n    rate: 0.5\n/nao/learner:\n  ros__parameters:\n    rate: 0.125\n");
        let own = own.path().to_str().unwrap();
        assert_eq!(rate(&["--ros-args", "--params-file", own, "-p", "rate:=0.25"]), 0.125);
        // A later -p for the node itself wins.
        assert_eq!(
            rate(&[
                "--ros-args",
                "--params-file",
                own,
                "-p",
                "rate:=0.25",
                "-p",
                "/nao/learner:rate:=0.375"
            ]),
            0.375
        );
        // rclcpp's own names pass in the node's own section too.
        let q = file(
            "/nao/learner:\n  ros__parameters:\n    qos_overrides:\n      /imu:\n        subscription:\n          depth: 5\n",
        );
        assert!(resolve(&["--ros-args", "--params-file", q.path().to_str().unwrap()]).is_ok());
        // An unknown name in -p for this node is refused, one for another node ignored.
        assert!(resolve(&["--ros-args", "-p", "/nao/learner:sede:=1"]).is_err());
        assert!(resolve(&["--ros-args", "-p", "/other:sede:=1"]).is_ok());
    }

    #[test]
    fn namespace_levels_join_into_the_node_key_as_in_rcl() {
        // rcl reads `nao: {learner: {ros__parameters: ...}}` as `/nao/learner`,
        // and a level may hold several nodes; `/nao: /learner:` is
        // `/nao//learner`, which matches no node.
        let f = file(
            "nao:\n  learner:\n    ros__parameters:\n      rate: 0.25\n      seed: 7\n  sim:\n    ros__parameters:\n      bogus: 1\n\
             /nao:\n  /learner:\n    ros__parameters:\n      seed: 8\n\
             other:\n  learner:\n    ros__parameters:\n      rate: 0.75\n",
        );
        let path = f.path().to_str().unwrap();
        let p = resolve(&["--ros-args", "--params-file", path]).unwrap();
        assert_eq!((p.double("rate"), p.integer("seed")), (0.25, 7));
        assert_eq!(
            read_sections(f.path()).unwrap(),
            [
                ("nao/learner".to_owned(), None),
                ("nao/sim".to_owned(), Some(6)),
                ("/nao//learner".to_owned(), None),
                ("other/learner".to_owned(), None)
            ]
        );
        // The node's own nested section refuses an unknown name, with its line.
        let f = file("# run\nnao:\n  learner:\n    ros__parameters:\n      sede: 1\n");
        let e = resolve(&["--ros-args", "--params-file", f.path().to_str().unwrap()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("'sede'") && e.contains("line 5"), "{e}");
        // A level with a value that is neither a level nor `ros__parameters`.
        let f = file("nao:\n  learner:\n    ros__parameters:\n      rate: 0.1\n    seed: 1\n");
        let e = resolve(&["--ros-args", "--params-file", f.path().to_str().unwrap()])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("'seed' of node 'nao/learner' is outside its `ros__parameters:`"),
            "{e}"
        );
        let f = file("nao:\n  learner:\n    seed: 1\n");
        let e = resolve(&["--ros-args", "--params-file", f.path().to_str().unwrap()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("node 'nao/learner' has no `ros__parameters:`"), "{e}");
    }

    #[test]
    fn node_key_matching_follows_rcl() {
        assert!(node_matches("/**", "/nao/learner"));
        assert!(node_matches("/nao/learner", "/nao/learner"));
        assert!(node_matches("nao/learner", "/nao/learner"));
        assert!(node_matches("/**/learner", "/nao/learner"));
        assert!(node_matches("/*/learner", "/nao/learner"));
        assert!(node_matches("/*/*", "/nao/learner"));
        assert!(node_matches("/*_indicator", "/stability_indicator"));
        assert!(
            !node_matches("/nao/learn*", "/nao/learner"),
            "a * not after / is a regex quantifier"
        );
        assert!(!node_matches("/stability_*", "/stability_indicator"));
        assert!(node_matches("learner", "/learner"));
        assert!(!node_matches("learner", "/nao/learner"));
        assert!(!node_matches("/nao/sim", "/nao/learner"));
    }
}
