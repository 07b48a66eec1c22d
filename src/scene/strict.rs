//! Fixed-length arrays read strictly. serde's `[T; N]` takes the first N elements of a TOML
//! array and silently drops the rest (`position_m = [0, -0.3, 0.35, 99]` would lose the 99);
//! these readers refuse any other length, naming the expected one. Use them with
//! `#[serde(deserialize_with = "strict::array")]` (or `strict::option_array` with
//! `#[serde(default)]` for an optional field).

use serde::de::{self, Deserialize, Deserializer, SeqAccess, Visitor};
use std::fmt;
use std::marker::PhantomData;

struct ExactVisitor<T, const N: usize>(PhantomData<T>);

impl<'de, T: Deserialize<'de>, const N: usize> Visitor<'de> for ExactVisitor<T, N> {
    type Value = [T; N];

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "an array of exactly {N} numbers")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[T; N], A::Error> {
        let mut items = Vec::with_capacity(N);
        while let Some(x) = seq.next_element::<T>()? {
            if items.len() == N {
                // Count the rest (already parsed, so bounded by the file) for the message.
                let mut n = N + 1;
                while seq.next_element::<de::IgnoredAny>()?.is_some() {
                    n += 1;
                }
                return Err(de::Error::invalid_length(n, &self));
            }
            items.push(x);
        }
        let n = items.len();
        items
            .try_into()
            .map_err(|_| de::Error::invalid_length(n, &self))
    }
}

/// Exactly `N` elements.
pub fn array<'de, D, T, const N: usize>(d: D) -> Result<[T; N], D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    d.deserialize_seq(ExactVisitor::<T, N>(PhantomData))
}

/// An optional field of exactly `N` elements (pair with `#[serde(default)]`).
pub fn option_array<'de, D, T, const N: usize>(d: D) -> Result<Option<[T; N]>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    array(d).map(Some)
}

/// A value of exactly `N` elements, for places that hold arrays directly (a sweep's axes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Exact<T, const N: usize>(pub [T; N]);

impl<'de, T: Deserialize<'de>, const N: usize> Deserialize<'de> for Exact<T, N> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        array(d).map(Exact)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    struct T {
        #[serde(deserialize_with = "array")]
        p: [f32; 3],
        #[serde(default, deserialize_with = "option_array")]
        q: Option<[f32; 2]>,
    }

    #[test]
    fn wrong_lengths_are_refused_with_the_expected_length() {
        let ok: T = toml::from_str("p = [1, 2, 3]\nq = [4, 5]").unwrap();
        assert_eq!(ok.p, [1.0, 2.0, 3.0]);
        assert_eq!(ok.q, Some([4.0, 5.0]));
        let none: T = toml::from_str("p = [1, 2, 3]").unwrap();
        assert_eq!(none.q, None);
        let long = toml::from_str::<T>("p = [0, -0.3, 0.35, 99]").unwrap_err();
        assert!(
            long.message()
                .contains("invalid length 4, expected an array of exactly 3 numbers"),
            "{long}"
        );
        let short = toml::from_str::<T>("p = [1, 2, 3]\nq = [1]").unwrap_err();
        assert!(short.message().contains("invalid length 1"), "{short}");
        assert_eq!(short.span().map(|s| s.start), Some(18));
    }
}
