//! Simulated dataset: sequence seeds and the fixed train/validation/test split.
//!
//! The paper's dataset is 100 sequences; here every sequence `id` is one
//! [`Scenario::random`] drawn from [`sequence_seed`]`(master_seed, id)`, so any sequence can be
//! regenerated alone, byte for byte, from `(master_seed, id)`.
//!
//! The split is fixed by the id alone and never depends on the number of sequences:
//! `id % 10` in `0..=7` → [`Split::Train`], `8` → [`Split::Validation`], `9` → [`Split::Test`]
//! (80/10/10 for 100 sequences).
//!
//! [`DatasetSpec::condition`] applies a held-out evaluation [`Condition`] on top of every
//! sequence's scenario (default [`Condition::Nominal`], the training distribution): the same
//! seeds and split, so a condition's test split is the nominal test split under that setting.

use crate::sim::rng::splitmix64;
use crate::sim::{Condition, Scenario, Simulator, MAX_DRONES};
use mdrone_core::RadarConfig;

/// Which part of the dataset a sequence belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Split {
    /// Training (ids with `id % 10 <= 7`).
    Train,
    /// Validation (`id % 10 == 8`).
    Validation,
    /// Test (`id % 10 == 9`).
    Test,
}

/// The fixed split of a sequence: `id % 10` 0..=7 → Train, 8 → Validation, 9 → Test.
pub fn split_of(sequence_id: u32) -> Split {
    match sequence_id % 10 {
        8 => Split::Validation,
        9 => Split::Test,
        _ => Split::Train,
    }
}

/// The scenario seed of sequence `sequence_id`:
/// `splitmix64(splitmix64(master_seed) ^ splitmix64(0x5E0_0000_0000 + id))` — a bijective mix
/// on each side, so distinct ids give distinct, uncorrelated seeds for one master seed.
pub fn sequence_seed(master_seed: u64, sequence_id: u32) -> u64 {
    splitmix64(splitmix64(master_seed) ^ splitmix64(0x5E0_0000_0000 + sequence_id as u64))
}

/// A dataset: how many sequences of how long, from which master seed, with which radar.
#[derive(Clone, Debug, PartialEq)]
pub struct DatasetSpec {
    /// Master seed (default `0x6d64726f6e65`, ASCII "mdrone").
    pub master_seed: u64,
    /// Number of sequences (default 100, the paper's count).
    pub sequences: u32,
    /// Length of each sequence, s (default 60).
    pub seconds: f64,
    /// Radar configuration (default [`RadarConfig::default`], the ISK 3-D profile).
    pub radar: RadarConfig,
    /// Held-out evaluation condition applied to every scenario (default
    /// [`Condition::Nominal`]: [`Scenario::random`] unchanged).
    pub condition: Condition,
    /// Drones per sequence (default 1: the single-drone dataset, [`Scenario::random`]
    /// unchanged). With more, every sequence keeps its single-drone scene and drone and
    /// gains extra drones ([`Scenario::with_drones`]).
    pub drones: DroneRange,
}

/// How many drones fly in each sequence: `min ..= max`, 1 … [`MAX_DRONES`]; a sequence's count
/// is drawn from its seed alone ([`DroneRange::count_for`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DroneRange {
    /// Fewest drones.
    pub min: u8,
    /// Most drones.
    pub max: u8,
}

impl DroneRange {
    /// One drone: the single-drone dataset.
    pub const ONE: DroneRange = DroneRange { min: 1, max: 1 };

    /// The drones of the sequence with scenario seed `seed`: `min` plus a draw from the seed's
    /// own mix (independent of every simulator stream), uniform over the range.
    pub fn count_for(&self, seed: u64) -> usize {
        let span = u64::from(self.max.saturating_sub(self.min)) + 1;
        usize::from(self.min) + (splitmix64(seed ^ 0xD0_0E5) % span) as usize
    }
    /// Whether this is the single-drone dataset.
    pub fn is_single(&self) -> bool {
        *self == Self::ONE
    }
}

impl std::fmt::Display for DroneRange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.min == self.max {
            write!(f, "{}", self.min)
        } else {
            write!(f, "{}-{}", self.min, self.max)
        }
    }
}

/// Why a drone count was refused.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("drones '{0}': give a count or a range such as 2-3, from 1 to {MAX_DRONES}")]
pub struct DroneRangeError(pub String);

impl std::str::FromStr for DroneRange {
    type Err = DroneRangeError;
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let bad = || DroneRangeError(text.to_string());
        let num = |t: &str| t.trim().parse::<u8>().map_err(|_| bad());
        let (min, max) = match text.split_once('-') {
            Some((a, b)) => (num(a)?, num(b)?),
            None => {
                let n = num(text)?;
                (n, n)
            }
        };
        if min < 1 || max < min || usize::from(max) > MAX_DRONES {
            return Err(bad());
        }
        Ok(DroneRange { min, max })
    }
}

impl Default for DatasetSpec {
    fn default() -> Self {
        DatasetSpec {
            master_seed: Self::DEFAULT_SEED,
            sequences: 100,
            seconds: 60.0,
            radar: RadarConfig::default(),
            condition: Condition::Nominal,
            drones: DroneRange::ONE,
        }
    }
}

impl DatasetSpec {
    /// The default master seed, `0x6d64726f6e65` (ASCII "mdrone").
    pub const DEFAULT_SEED: u64 = 0x6d64_726f_6e65;

    /// Sequence ids `0..sequences`, optionally only those of one split, ascending.
    pub fn ids(&self, split: Option<Split>) -> Vec<u32> {
        (0..self.sequences)
            .filter(|&id| split.is_none_or(|s| split_of(id) == s))
            .collect()
    }

    /// The scenario of sequence `id`: [`Scenario::random`] with [`DatasetSpec::condition`]
    /// applied, then [`DatasetSpec::drones`] drones in all.
    pub fn scenario(&self, id: u32) -> Scenario {
        let seed = sequence_seed(self.master_seed, id);
        let mut s = Scenario::random(seed, &self.radar, self.seconds);
        self.condition.apply(&mut s);
        if !self.drones.is_single() {
            s = s.with_drones(self.drones.count_for(seed));
        }
        s
    }

    /// The simulator of sequence `id`.
    pub fn simulator(&self, id: u32) -> Simulator {
        Simulator::new(self.scenario(id))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dataset_split_is_80_10_10_and_fixed() {
        let spec = DatasetSpec::default();
        assert_eq!(spec.ids(None).len(), 100);
        assert_eq!(spec.ids(Some(Split::Train)).len(), 80);
        assert_eq!(
            spec.ids(Some(Split::Validation)),
            vec![8, 18, 28, 38, 48, 58, 68, 78, 88, 98]
        );
        assert_eq!(
            spec.ids(Some(Split::Test)),
            vec![9, 19, 29, 39, 49, 59, 69, 79, 89, 99]
        );
        assert_eq!(split_of(0), Split::Train);
        assert_eq!(split_of(7), Split::Train);
        assert_eq!(split_of(1008), Split::Validation);
        assert_eq!(split_of(u32::MAX), Split::Train); // 4294967295 % 10 == 5
    }

    #[test]
    fn dataset_seeds_distinct_and_stable() {
        let spec = DatasetSpec::default();
        let seeds: std::collections::HashSet<u64> = (0..1000)
            .map(|i| sequence_seed(spec.master_seed, i))
            .collect();
        assert_eq!(seeds.len(), 1000);
        assert_eq!(sequence_seed(1, 2), sequence_seed(1, 2));
        assert_ne!(sequence_seed(1, 2), sequence_seed(2, 2));
        assert_eq!(spec.master_seed.to_be_bytes()[2..], *b"mdrone");
    }

    #[test]
    fn dataset_simulator_matches_scenario() {
        let spec = DatasetSpec {
            seconds: 0.5,
            ..DatasetSpec::default()
        };
        let sim = spec.simulator(3);
        assert_eq!(sim.scenario().seed, sequence_seed(spec.master_seed, 3));
        assert_eq!(sim.num_frames(), 5);
        assert_eq!(*sim.scenario(), spec.scenario(3));
    }

    #[test]
    fn dataset_condition_applies_on_top_of_the_nominal_scenario() {
        let nominal = DatasetSpec {
            seconds: 0.5,
            ..DatasetSpec::default()
        };
        assert_eq!(nominal.condition, Condition::Nominal);
        let seed = sequence_seed(nominal.master_seed, 9);
        assert_eq!(
            nominal.scenario(9),
            Scenario::random(seed, &nominal.radar, 0.5)
        );
        for c in Condition::HELD_OUT {
            let spec = DatasetSpec {
                condition: c,
                ..nominal.clone()
            };
            let mut want = nominal.scenario(9);
            c.apply(&mut want);
            assert_eq!(spec.scenario(9), want, "{c}");
            assert_ne!(spec.scenario(9), nominal.scenario(9), "{c}");
            assert_eq!(spec.ids(Some(Split::Test)), nominal.ids(Some(Split::Test)));
        }
    }

    #[test]
    fn dataset_drones_add_to_the_single_drone_scene() {
        let one = DatasetSpec {
            seconds: 20.0,
            ..DatasetSpec::default()
        };
        let multi = DatasetSpec {
            drones: "2-3".parse().unwrap(),
            ..one.clone()
        };
        let mut counts = [0usize; 5];
        for id in [9, 19, 29, 39] {
            let single = one.scenario(id);
            let s = multi.scenario(id);
            // The single-drone scene, drone and flight are kept.
            assert_eq!(s.drone, single.drone);
            assert_eq!(s.trajectory, single.trajectory);
            assert_eq!(s.clutter, single.clutter);
            assert!((2..=3).contains(&s.drone_count()), "{}", s.drone_count());
            counts[s.drone_count()] += 1;
            let sep = s.min_separation_m().unwrap();
            assert!(sep >= crate::sim::MIN_SEPARATION_M, "{id}: {sep}");
            // Seeds to bytes: the same spec gives the same scene.
            assert_eq!(s, multi.scenario(id));
        }
        assert!(counts[2] > 0 && counts[3] > 0, "{counts:?}");
        for bad in ["0", "5", "3-2", "x", "1-9", ""] {
            assert!(bad.parse::<DroneRange>().is_err(), "{bad}");
        }
        assert_eq!("2".parse::<DroneRange>().unwrap().to_string(), "2");
        assert_eq!("2-3".parse::<DroneRange>().unwrap().to_string(), "2-3");
    }
}
