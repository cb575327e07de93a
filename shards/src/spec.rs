//! `--shard K/N`: which of N shards this process is (0-based).

use crate::ShardError;
use std::fmt;
use std::str::FromStr;

/// Shard `k` of `n` (0-based: `0 <= k < n`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ShardSpec {
    /// This shard's index, 0-based.
    pub k: usize,
    /// The number of shards.
    pub n: usize,
}

impl ShardSpec {
    /// The whole work list as one shard.
    pub const WHOLE: ShardSpec = ShardSpec { k: 0, n: 1 };

    /// The report file name, `K-of-N.json`.
    pub fn file_name(&self) -> String {
        format!("{}-of-{}.json", self.k, self.n)
    }

    /// The inverse of [`Self::file_name`]; `None` for any other name.
    pub fn from_file_name(name: &str) -> Option<ShardSpec> {
        let (k, n) = name.strip_suffix(".json")?.split_once("-of-")?;
        let spec = ShardSpec {
            k: k.parse().ok()?,
            n: n.parse().ok()?,
        };
        (spec.k < spec.n && spec.file_name() == name).then_some(spec)
    }
}

impl FromStr for ShardSpec {
    type Err = ShardError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || ShardError::Spec(s.to_string());
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let k: usize = k.trim().parse().map_err(|_| bad())?;
        let n: usize = n.trim().parse().map_err(|_| bad())?;
        if n == 0 || k >= n {
            return Err(bad());
        }
        Ok(ShardSpec { k, n })
    }
}

impl fmt::Display for ShardSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_k_of_n_and_refuses_the_rest() {
        assert_eq!(
            "2/7".parse::<ShardSpec>().unwrap(),
            ShardSpec { k: 2, n: 7 }
        );
        assert_eq!("0/1".parse::<ShardSpec>().unwrap(), ShardSpec::WHOLE);
        for bad in ["7/7", "1/0", "0", "a/2", "-1/2", "1/2/3", ""] {
            let e = bad.parse::<ShardSpec>().unwrap_err().to_string();
            assert!(e.contains("expected K/N"), "{bad}: {e}");
        }
    }

    #[test]
    fn file_names_round_trip() {
        let s = ShardSpec { k: 3, n: 12 };
        assert_eq!(s.file_name(), "3-of-12.json");
        assert_eq!(ShardSpec::from_file_name("3-of-12.json"), Some(s));
        for other in [
            "12-of-12.json",
            "03-of-12.json",
            "3-of-12.json.tmp",
            "x.json",
        ] {
            assert_eq!(ShardSpec::from_file_name(other), None, "{other}");
        }
    }
}
