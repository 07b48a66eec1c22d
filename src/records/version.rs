//! The `format_version` every record carries: an integer that names the shape of its file.

use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::borrow::Cow;

/// The format version `V` of a record: written as the integer `V`; read back only when it is
/// `V` (a later liquidsim's file is refused with the reason rather than misread). Its JSON
/// Schema is `{"type": "integer", "const": V}`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct FormatVersion<const V: u32>;

impl<const V: u32> FormatVersion<V> {
    /// The version number.
    pub const NUMBER: u32 = V;
}

impl<const V: u32> Serialize for FormatVersion<V> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u32(V)
    }
}

impl<'de, const V: u32> Deserialize<'de> for FormatVersion<V> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let v = u64::deserialize(d)?;
        match v {
            v if v == u64::from(V) => Ok(FormatVersion),
            v if v > u64::from(V) => Err(D::Error::custom(format!(
                "format_version {v} is newer than this liquidsim reads ({V}): the file was written by a later liquidsim; update liquidsim to read it"
            ))),
            v => Err(D::Error::custom(format!(
                "format_version {v} is not one this liquidsim reads ({V}; versions start at 1)"
            ))),
        }
    }
}

impl<const V: u32> JsonSchema for FormatVersion<V> {
    fn inline_schema() -> bool {
        true
    }

    fn schema_name() -> Cow<'static, str> {
        format!("FormatVersion{V}").into()
    }

    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "type": "integer",
            "const": V,
            "description": "The version of this file's format (docs/schema/README.md): a reader refuses a version it does not know."
        })
    }
}

#[cfg(test)]
mod tests {
    use super::FormatVersion;

    #[test]
    fn a_version_reads_back_only_as_itself() {
        type V1 = FormatVersion<1>;
        assert_eq!(serde_json::to_string(&V1::default()).unwrap(), "1");
        assert_eq!(serde_json::from_str::<V1>("1").unwrap(), FormatVersion);
        let newer = serde_json::from_str::<V1>("2").unwrap_err().to_string();
        assert!(
            newer.contains("format_version 2 is newer than this liquidsim reads (1)"),
            "{newer}"
        );
        let zero = serde_json::from_str::<V1>("0").unwrap_err().to_string();
        assert!(zero.contains("format_version 0 is not one"), "{zero}");
        assert!(serde_json::from_str::<V1>("\"1\"").is_err());
        assert!(serde_json::from_str::<V1>("1.5").is_err());
    }
}
