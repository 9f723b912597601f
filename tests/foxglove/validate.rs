//! A JSON Schema validator of the subset our channels' schemas use (the official Foxglove ones
//! included): `type`, `properties`, `required`, `items`, `oneOf`, `const`, `enum`, `minimum`,
//! `maximum`; `title`, `description`, `$comment` and `contentEncoding` are annotations. A keyword
//! outside the subset is an error, so a schema the validator does not understand never passes.
//! Stricter than JSON Schema in one way: a message field the schema does not declare is an
//! error (it would be invisible to a reader that follows the schema).

use serde_json::Value;

const ANNOTATIONS: [&str; 4] = ["title", "description", "$comment", "contentEncoding"];
const ASSERTIONS: [&str; 9] =
    ["type", "properties", "required", "items", "oneOf", "const", "enum", "minimum", "maximum"];

/// Checks `value` against `schema`; the first problem, with its JSON path, as the error.
pub fn validate(schema: &Value, value: &Value) -> Result<(), String> {
    check(schema, value, "$")
}

fn has_type(ty: &str, v: &Value) -> Result<bool, String> {
    Ok(match ty {
        "object" => v.is_object(),
        "array" => v.is_array(),
        "string" => v.is_string(),
        "boolean" => v.is_boolean(),
        "number" => v.is_number(),
        "integer" => v.is_i64() || v.is_u64() || v.as_f64().is_some_and(|x| x.fract() == 0.0),
        other => return Err(format!("unknown type {other}")),
    })
}

fn check(schema: &Value, v: &Value, at: &str) -> Result<(), String> {
    let s = schema.as_object().ok_or_else(|| format!("{at}: schema is not an object"))?;
    if let Some(k) =
        s.keys().find(|k| !ANNOTATIONS.contains(&k.as_str()) && !ASSERTIONS.contains(&k.as_str()))
    {
        return Err(format!("{at}: unsupported keyword {k}"));
    }
    if let Some(ty) = s.get("type") {
        let ty = ty.as_str().ok_or_else(|| format!("{at}: type is not a string"))?;
        if !has_type(ty, v)? {
            return Err(format!("{at}: {v} is not of type {ty}"));
        }
    }
    if let Some(c) = s.get("const")
        && c != v
    {
        return Err(format!("{at}: {v} is not {c}"));
    }
    if let Some(options) = s.get("enum").and_then(Value::as_array)
        && !options.contains(v)
    {
        return Err(format!("{at}: {v} is not one of {options:?}"));
    }
    let x = v.as_f64();
    if let (Some(min), Some(x)) = (s.get("minimum").and_then(Value::as_f64), x)
        && x < min
    {
        return Err(format!("{at}: {x} < minimum {min}"));
    }
    if let (Some(max), Some(x)) = (s.get("maximum").and_then(Value::as_f64), x)
        && x > max
    {
        return Err(format!("{at}: {x} > maximum {max}"));
    }
    if let Some(options) = s.get("oneOf").and_then(Value::as_array) {
        let matching = options.iter().filter(|o| check(o, v, at).is_ok()).count();
        if matching != 1 {
            return Err(format!("{at}: {v} matches {matching} of the oneOf options, not exactly one"));
        }
    }
    if let Some(object) = v.as_object() {
        let props = s.get("properties").and_then(Value::as_object);
        for name in s.get("required").and_then(Value::as_array).into_iter().flatten() {
            let name = name.as_str().ok_or_else(|| format!("{at}: required name is not a string"))?;
            if !object.contains_key(name) {
                return Err(format!("{at}: missing required field {name}"));
            }
        }
        if let Some(props) = props {
            for (name, field) in object {
                let sub =
                    props.get(name).ok_or_else(|| format!("{at}: field {name} is not in the schema"))?;
                check(sub, field, &format!("{at}.{name}"))?;
            }
        }
    }
    if let (Some(items), Some(array)) = (s.get("items"), v.as_array()) {
        for (i, item) in array.iter().enumerate() {
            check(items, item, &format!("{at}[{i}]"))?;
        }
    }
    Ok(())
}
