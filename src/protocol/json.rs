//! The light document as JSON (`--format json`): the same content as the XML, with the
//! field names of the Rust types (`snake_case`), colours as `"#rrggbb"` strings and absent
//! optional parts (`timing`, `raw`, a warning's `time`) left out.

use super::{Lighting, ProtocolError, VERSION};

/// Write a light document as pretty-printed JSON.
pub fn to_string(doc: &Lighting) -> String {
    let mut s = serde_json::to_string_pretty(doc).unwrap_or_default();
    s.push('\n');
    s
}

/// Read a light document from JSON, refusing versions newer than [`VERSION`].
pub fn from_str(text: &str) -> Result<Lighting, ProtocolError> {
    let value: serde_json::Value =
        serde_json::from_str(text).map_err(|e| ProtocolError::Json(e.to_string()))?;
    match value.get("version").and_then(|v| v.as_u64()) {
        Some(v) if v >= 1 && v <= u64::from(VERSION) => {}
        Some(v) => {
            return Err(ProtocolError::UnsupportedVersion {
                found: v.to_string(),
            })
        }
        None => return Err(ProtocolError::Json("missing numeric \"version\"".into())),
    }
    serde_json::from_value(value).map_err(|e| ProtocolError::Json(e.to_string()))
}

/// Serde adapter: `Option<[u8; 3]>` as `"#rrggbb"` or `null`.
pub mod hex_option {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &Option<[u8; 3]>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(c) => s.serialize_str(&crate::protocol::xml::hex_colour(*c)),
            None => s.serialize_none(),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[u8; 3]>, D::Error> {
        let v: Option<String> = Option::deserialize(d)?;
        match v {
            None => Ok(None),
            Some(s) => crate::protocol::xml::parse_hex_colour(&s)
                .map(Some)
                .ok_or_else(|| serde::de::Error::custom(format!("'{s}' is not #rrggbb"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::xml;

    #[test]
    fn json_carries_the_same_content_as_xml() {
        let doc = xml::from_str(include_str!("../../fixtures/lighting/sample.xml")).unwrap();
        let text = to_string(&doc);
        let back = from_str(&text).unwrap();
        assert_eq!(back, doc);
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["analyses"][0]["colour"]["average"], "#c89a46");
        assert_eq!(v["analyses"][0]["setup"]["type"], "ThreePoint");
    }

    #[test]
    fn newer_json_version_is_refused() {
        let r = from_str(
            r#"{"version": 7, "generator": "", "analyses": [], "cuts": [], "warnings": []}"#,
        );
        assert!(matches!(r, Err(ProtocolError::UnsupportedVersion { .. })));
        assert!(matches!(from_str("{"), Err(ProtocolError::Json(_))));
    }
}
