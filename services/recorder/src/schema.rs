//! JSON schemas of the bus payloads, derived from the payloads themselves
//! (their JSON shape), so a schema can never disagree with its type.

use ipc_types::Stream;
use serde_json::{json, Value};

use crate::AnySample;

/// The JSON schema (draft 2020-12) of `stream`'s payload, as the MCAP
/// channel's `jsonschema` schema.
pub fn json_schema(stream: Stream) -> Value {
    let mut schema = schema_of(&AnySample::default_of(stream).to_json());
    schema["$schema"] = json!("https://json-schema.org/draft/2020-12/schema");
    schema["title"] = json!(AnySample::type_name(stream));
    schema
}

/// The schema of one JSON value's shape: objects with their properties,
/// arrays with their item schema, integers and numbers.
fn schema_of(value: &Value) -> Value {
    match value {
        Value::Object(fields) => {
            let properties: serde_json::Map<String, Value> =
                fields.iter().map(|(k, v)| (k.clone(), schema_of(v))).collect();
            json!({ "type": "object", "properties": properties })
        }
        Value::Array(items) => match items.first() {
            Some(first) => {
                json!({ "type": "array", "items": schema_of(first), "minItems": items.len(), "maxItems": items.len() })
            }
            None => json!({ "type": "array" }),
        },
        Value::Number(n) if n.is_u64() || n.is_i64() => json!({ "type": "integer" }),
        Value::Number(_) => json!({ "type": "number" }),
        Value::Bool(_) => json!({ "type": "boolean" }),
        Value::String(_) => json!({ "type": "string" }),
        Value::Null => json!({}),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pose_schema_names_its_fields_and_units_shape() {
        let schema = json_schema(Stream::Pose);
        assert_eq!(schema["title"], "flightstack.Pose");
        let props = &schema["properties"];
        assert_eq!(props["header"]["properties"]["timestamp_ns"]["type"], "integer");
        assert_eq!(props["position_m"]["maxItems"], 3);
        assert_eq!(props["orientation_wxyz"]["items"]["type"], "number");
        assert_eq!(props["latency_s"]["type"], "number");
    }
}
