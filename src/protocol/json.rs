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
///
/// One pass: the text is deserialised straight into the document (no intermediate
/// `serde_json::Value`). Only when that fails is the text read again for its `version`, so
/// that a newer document is refused as such rather than by the field it fails on.
pub fn from_str(text: &str) -> Result<Lighting, ProtocolError> {
    match serde_json::from_str::<Lighting>(text) {
        Ok(doc) => {
            check_version(Some(u64::from(doc.version)))?;
            Ok(doc)
        }
        Err(e) => {
            /// Only the version of a document, all else skipped.
            #[derive(serde::Deserialize)]
            struct Versioned {
                version: Option<serde_json::Value>,
            }
            if let Ok(v) = serde_json::from_str::<Versioned>(text) {
                check_version(v.version.as_ref().and_then(serde_json::Value::as_u64))?;
            }
            Err(ProtocolError::Json(e.to_string()))
        }
    }
}

/// A version this reader understands (1 to [`VERSION`]); `None` when there is no numeric
/// one.
fn check_version(version: Option<u64>) -> Result<(), ProtocolError> {
    match version {
        Some(v) if v >= 1 && v <= u64::from(VERSION) => Ok(()),
        Some(v) => Err(ProtocolError::UnsupportedVersion {
            found: v.to_string(),
        }),
        None => Err(ProtocolError::Json("missing numeric \"version\"".into())),
    }
}

/// Serde adapter: `Option<[u8; 3]>` as `"#rrggbb"` or `null`.
pub mod hex_option {
    use serde::{Deserialize, Deserializer, Serializer};

    /// Writes `Some` colour as its `"#rrggbb"` string and `None` as `null`.
    pub fn serialize<S: Serializer>(v: &Option<[u8; 3]>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(c) => s.serialize_str(&crate::common::colour::format_hex(*c)),
            None => s.serialize_none(),
        }
    }

    /// Reads `"#rrggbb"` (the `#` optional) or `null` as `None`; any other string is an error.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[u8; 3]>, D::Error> {
        let v: Option<String> = Option::deserialize(d)?;
        match v {
            None => Ok(None),
            Some(s) => crate::common::colour::parse_hex(&s)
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

    #[test]
    fn a_newer_version_is_refused_even_when_its_fields_differ() {
        // Version 2 might rename the fields: refused for its version, not for a field.
        let r = from_str(r#"{"version": 2, "analyses_v2": []}"#);
        assert!(
            matches!(&r, Err(ProtocolError::UnsupportedVersion { found }) if found == "2"),
            "{r:?}"
        );
        // A version too large for the document's integer type is still a version.
        let r = from_str(r#"{"version": 9000000000, "generator": ""}"#);
        assert!(
            matches!(&r, Err(ProtocolError::UnsupportedVersion { found }) if found == "9000000000"),
            "{r:?}"
        );
        for doc in [
            r#"{"generator": "", "analyses": [], "cuts": [], "warnings": []}"#,
            r#"{"version": "1", "generator": "", "analyses": [], "cuts": [], "warnings": []}"#,
            r#"{"version": 1.5, "generator": "", "analyses": [], "cuts": [], "warnings": []}"#,
        ] {
            match from_str(doc) {
                Err(ProtocolError::Json(m)) => assert!(m.contains("version"), "{m}"),
                other => panic!("{doc}: {other:?}"),
            }
        }
        match from_str(
            r#"{"version": 0, "generator": "", "analyses": [], "cuts": [], "warnings": []}"#,
        ) {
            Err(ProtocolError::UnsupportedVersion { found }) => assert_eq!(found, "0"),
            other => panic!("{other:?}"),
        }
        // A known version with a broken field names the field and its place.
        match from_str(
            r#"{"version": 1, "generator": 7, "analyses": [], "cuts": [], "warnings": []}"#,
        ) {
            Err(ProtocolError::Json(m)) => assert!(m.contains("line 1"), "{m}"),
            other => panic!("{other:?}"),
        }
    }
}
