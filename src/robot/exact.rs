//! Serde readers of fixed-length number arrays that refuse another length: TOML's reader fills
//! a `[f64; 2]` from the first two numbers of a longer list and drops the rest, so a point
//! written with a third coordinate, or a base with three numbers, would be read silently cut.

use serde::de::{Deserialize, Deserializer, Error};

fn exactly<E: Error, const N: usize>(v: Vec<f64>) -> Result<[f64; N], E> {
    let len = v.len();
    v.try_into()
        .map_err(|_| E::invalid_length(len, &format!("exactly {N} numbers").as_str()))
}

/// `[f64; N]` from a list of exactly N numbers.
pub fn array<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<[f64; N], D::Error> {
    exactly(Vec::<f64>::deserialize(d)?)
}

/// An optional `[f64; N]`, exactly N numbers when given.
pub fn option<'de, D: Deserializer<'de>, const N: usize>(
    d: D,
) -> Result<Option<[f64; N]>, D::Error> {
    Option::<Vec<f64>>::deserialize(d)?.map(exactly).transpose()
}

/// An optional list of `[f64; N]`, each exactly N numbers.
pub fn option_list<'de, D: Deserializer<'de>, const N: usize>(
    d: D,
) -> Result<Option<Vec<[f64; N]>>, D::Error> {
    match Option::<Vec<Vec<f64>>>::deserialize(d)? {
        Some(list) => list
            .into_iter()
            .map(exactly)
            .collect::<Result<_, _>>()
            .map(Some),
        None => Ok(None),
    }
}
