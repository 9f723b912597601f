//! Setting a scenario field by its path (`filter.horizon_steps`, `drones[0].start`,
//! `drones[*].start_yaw_rad`): the typed scenario is written as a JSON tree, the value is set in
//! the tree, and the tree is read back into the typed scenario, so every override goes through
//! the same types as a scenario file (and then through the same validation).

use crate::scenario::Scenario;
use serde_json::Value as Json;

/// One segment of a field path.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Segment {
    Field(String),
    Index(usize),
    Every,
}

/// Parses `a.b[2].c` / `drones[*].x` into segments; the error says what is wrong.
fn parse_path(path: &str) -> Result<Vec<Segment>, String> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (name, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(format!(
                "`{path}` is not a field path (e.g. `filter.horizon_steps`, `drones[0].start`)"
            ));
        }
        out.push(Segment::Field(name.to_owned()));
        while !rest.is_empty() {
            let close = rest.find(']').ok_or_else(|| format!("`{path}`: `[` without `]`"))?;
            let inner = &rest[1..close];
            out.push(if inner == "*" {
                Segment::Every
            } else {
                Segment::Index(
                    inner.parse().map_err(|_| format!("`{path}`: `[{inner}]` is not an index or `*`"))?,
                )
            });
            rest = &rest[close + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return Err(format!("`{path}` is not a field path"));
            }
        }
    }
    Ok(out)
}

/// Sets `path` to `value` in `tree`; `at` is the part of the path already walked (for errors).
fn set(tree: &mut Json, path: &[Segment], value: &Json, at: &str) -> Result<(), String> {
    let Some((first, rest)) = path.split_first() else {
        *tree = value.clone();
        return Ok(());
    };
    match (first, tree) {
        (Segment::Field(name), Json::Object(map)) => {
            let known: Vec<String> = map.keys().cloned().collect();
            let child = map
                .get_mut(name)
                .ok_or_else(|| format!("`{at}` has no field `{name}` (its fields: {})", known.join(", ")))?;
            let at = if at.is_empty() { name.clone() } else { format!("{at}.{name}") };
            set(child, rest, value, &at)
        }
        (Segment::Index(i), Json::Array(items)) => {
            let len = items.len();
            let child = items.get_mut(*i).ok_or_else(|| format!("`{at}` has {len} entries, no [{i}]"))?;
            set(child, rest, value, &format!("{at}[{i}]"))
        }
        (Segment::Every, Json::Array(items)) => {
            for (i, child) in items.iter_mut().enumerate() {
                set(child, rest, value, &format!("{at}[{i}]"))?;
            }
            Ok(())
        }
        (Segment::Field(name), Json::Null) if !at.is_empty() => Err(format!(
            "`{at}` is not set in this scenario (`None`), so it has no field `{name}`: set `{at}` as a whole"
        )),
        (segment, other) => {
            let what = match other {
                Json::Object(_) => "a struct",
                Json::Array(_) => "a list",
                _ => "a value",
            };
            let want = match segment {
                Segment::Field(_) => "a field",
                _ => "an index",
            };
            Err(format!("`{at}` is {what}, it has no {want} to set"))
        }
    }
}

/// The scenario with every `(path, value)` set, in order; the error names the path.
pub fn apply(scenario: &Scenario, overrides: &[(String, ron::Value)]) -> Result<Scenario, String> {
    let mut tree =
        serde_json::to_value(scenario).map_err(|e| format!("cannot write the scenario as a tree: {e}"))?;
    for (path, value) in overrides {
        let segments = parse_path(path)?;
        let json = to_json(value).map_err(|e| format!("`{path}` = {}: {e}", show(value)))?;
        set(&mut tree, &segments, &json, "").map_err(|e| format!("`{path}`: {e}"))?;
        // Read back after each override, so the error names the one that does not fit.
        serde_json::from_value::<Scenario>(tree.clone())
            .map_err(|e| format!("`{path}` = {}: {e}", show(value)))?;
    }
    serde_json::from_value(tree).map_err(|e| format!("the overridden scenario does not read back: {e}"))
}

/// A RON value as JSON (RON tuples and lists become arrays, `Some(x)` becomes `x`).
fn to_json(value: &ron::Value) -> Result<Json, String> {
    Ok(match value {
        ron::Value::Bool(b) => Json::Bool(*b),
        ron::Value::Char(c) => Json::String(c.to_string()),
        ron::Value::String(s) => Json::String(s.clone()),
        ron::Value::Unit | ron::Value::Option(None) => Json::Null,
        ron::Value::Option(Some(v)) => to_json(v)?,
        ron::Value::Seq(items) => Json::Array(items.iter().map(to_json).collect::<Result<_, _>>()?),
        ron::Value::Map(map) => {
            let mut out = serde_json::Map::new();
            for (k, v) in map.iter() {
                let key = match k {
                    ron::Value::String(s) => s.clone(),
                    other => return Err(format!("a map key must be a name, not {}", show(other))),
                };
                out.insert(key, to_json(v)?);
            }
            Json::Object(out)
        }
        ron::Value::Number(n) => number(n)?,
        ron::Value::Bytes(_) => return Err("bytes are not a scenario value".into()),
    })
}

fn number(n: &ron::Number) -> Result<Json, String> {
    use ron::Number as N;
    let int = |v: i128| -> Json { if v >= 0 { Json::from(v as u64) } else { Json::from(v as i64) } };
    Ok(match *n {
        N::I8(v) => int(v.into()),
        N::I16(v) => int(v.into()),
        N::I32(v) => int(v.into()),
        N::I64(v) => int(v.into()),
        N::U8(v) => int(v.into()),
        N::U16(v) => int(v.into()),
        N::U32(v) => int(v.into()),
        N::U64(v) => int(v.into()),
        N::F32(v) => float(f64::from(v.get()))?,
        N::F64(v) => float(v.get())?,
        _ => return Err("a number of a kind a scenario does not use".into()),
    })
}

fn float(v: f64) -> Result<Json, String> {
    serde_json::Number::from_f64(v).map(Json::Number).ok_or_else(|| format!("{v} is not a finite number"))
}

/// A value as the RON text a user would write.
pub fn show(value: &ron::Value) -> String {
    ron::to_string(value).unwrap_or_else(|_| format!("{value:?}"))
}

#[cfg(test)]
mod test {
    use super::*;
    use crate::scenario::LoadedScenario;

    fn maze() -> Scenario {
        LoadedScenario::builtin("paper_maze").unwrap().unwrap().scenario
    }

    fn value(text: &str) -> ron::Value {
        ron::from_str(text).unwrap()
    }

    #[test]
    fn paths_parse_fields_indices_and_wildcards() {
        assert_eq!(
            parse_path("drones[*].start").unwrap(),
            vec![Segment::Field("drones".into()), Segment::Every, Segment::Field("start".into())]
        );
        assert_eq!(parse_path("a[1][2]").unwrap().len(), 3);
        for bad in ["", "a..b", "a[", "a[x]", "a b", "a[1]b"] {
            assert!(parse_path(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn overrides_set_nested_fields_and_leave_the_rest() {
        let base = maze();
        let overrides = vec![
            ("filter.horizon_steps".to_owned(), value("30")),
            ("disturbance.force_box_n".to_owned(), value("(0.001, 0.002, 0.003)")),
            ("drones[*].start_yaw_rad".to_owned(), value("0.1")),
            ("filter.enabled".to_owned(), value("false")),
            ("on_collision".to_owned(), value("\"Continue\"")),
            ("controller.lqr.position".to_owned(), value("(2.0, 2.0, 3.0)")),
        ];
        let s = apply(&base, &overrides).unwrap();
        assert_eq!(s.filter.horizon_steps, 30);
        assert!(!s.filter.enabled);
        assert_eq!(s.disturbance.force_box_n, [0.001, 0.002, 0.003]);
        assert!(s.drones.iter().all(|d| d.start_yaw_rad == 0.1));
        let mut expected = base.clone();
        expected.filter.horizon_steps = 30;
        expected.filter.enabled = false;
        expected.disturbance.force_box_n = [0.001, 0.002, 0.003];
        expected.on_collision = crate::scenario::CollisionPolicySpec::Continue;
        expected.controller.lqr.position = [2.0, 2.0, 3.0];
        for d in &mut expected.drones {
            d.start_yaw_rad = 0.1;
        }
        assert_eq!(s, expected);
        // No override: the same scenario, bit for bit.
        assert_eq!(apply(&base, &[]).unwrap(), base);
    }

    #[test]
    fn a_wrong_path_or_type_names_the_path_and_what_is_there() {
        let base = maze();
        let e = apply(&base, &[("filter.horizon".into(), value("3"))]).unwrap_err();
        assert!(e.contains("filter.horizon") && e.contains("horizon_steps"), "{e}");
        let e = apply(&base, &[("filter.horizon_steps".into(), value("2.5"))]).unwrap_err();
        assert!(e.contains("filter.horizon_steps") && e.contains("2.5"), "{e}");
        let e = apply(&base, &[("drones[9].start".into(), value("(0, 0, 1)"))]).unwrap_err();
        assert!(e.contains("no [9]"), "{e}");
        let e = apply(&base, &[("seed.x".into(), value("1"))]).unwrap_err();
        assert!(e.contains("`seed` is a value"), "{e}");
    }
}
