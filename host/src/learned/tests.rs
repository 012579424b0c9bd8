//! The learned estimator's int8 network against its `f32` source, its blob under damage, the
//! mirror augmentation, training on a tiny split, and the shipped model.

use mdrone_core::estimators::learned::{INPUT_LEN, OUTPUTS};
use mdrone_core::nn::mlp::Mlp;
use mdrone_core::Sample;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use super::data::{candidate_error_cm, split_data};
use super::float::LearnedNet;
use super::quantize::{int8_error_cm, to_blob};
use super::score::mean_error_cm;
#[cfg(feature = "train")]
use super::train::{mirror, train, TrainConfig};
use super::LearnedModel;
use crate::dataset::{DatasetSpec, Split};

fn inputs(n: usize, seed: u64) -> Vec<[i8; INPUT_LEN]> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let mut x = [0i8; INPUT_LEN];
            for v in x.iter_mut() {
                *v = rng.random_range(-127..=127);
            }
            x
        })
        .collect()
}

#[test]
fn int8_network_follows_the_float_network() {
    for (history, cross) in [(3, true), (0, false)] {
        let f = LearnedNet::random(&[64, 32], 5, 32, history, cross, true);
        let cal: Vec<Vec<f32>> = inputs(64, 1).iter().map(|x| f.real_input(x)).collect();
        let blob = to_blob(&f, &cal).unwrap();
        let q = Mlp::parse(&blob).unwrap();
        assert_eq!((q.inputs(), q.outputs()), (INPUT_LEN, OUTPUTS));
        assert_eq!(q.settings.history as usize, history);
        let test = inputs(32, 2);
        let want: Vec<[f32; OUTPUTS]> = test.iter().map(|x| f.forward(x)).collect();
        let (mut worst, mut span) = (0.0f32, 0.0f32);
        for (x, w) in test.iter().zip(&want) {
            let mut m = *x;
            mdrone_core::estimators::learned::mask(&mut m, history, f.flags());
            let mut got = [0.0f32; OUTPUTS];
            q.forward(&m, &mut got).unwrap();
            for i in 0..OUTPUTS {
                worst = worst.max((got[i] - w[i]).abs());
            }
        }
        for i in 0..OUTPUTS {
            let (lo, hi) = want
                .iter()
                .fold((f32::MAX, f32::MIN), |a, o| (a.0.min(o[i]), a.1.max(o[i])));
            span = span.max(hi - lo);
        }
        assert!(span > 0.0);
        // Measured: 4.4 % of the span worst over 32 frames of uniformly random features (the
        // hardest case for the hidden layers' int8 grids); the shipped model on real frames
        // is checked below.
        assert!(
            worst <= 0.06 * span,
            "int8 differs by {worst} over an output span of {span}"
        );
    }
}

#[test]
fn a_damaged_blob_is_an_error_never_a_panic() {
    let f = LearnedNet::random(&[16], 7, 32, 3, true, true);
    let cal: Vec<Vec<f32>> = inputs(8, 3).iter().map(|x| f.real_input(x)).collect();
    let blob = to_blob(&f, &cal).unwrap();
    assert!(Mlp::parse(&blob).is_ok());
    for n in 0..blob.len() {
        assert!(
            Mlp::parse(&blob[..n]).is_err(),
            "a blob cut at {n} bytes parsed"
        );
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
    for _ in 0..500 {
        let mut b = blob.clone();
        let i = rng.random_range(0..b.len());
        b[i] ^= 1 << rng.random_range(0..8);
        assert!(
            Mlp::parse(&b).is_err(),
            "a blob with byte {i} flipped parsed"
        );
    }
    // A consistent blob whose shape is not the estimator's is refused at setup.
    let radar = mdrone_core::RadarConfig::default();
    let p = mdrone_core::dsp::ProcessingConfig::default();
    let storage = vec![mdrone_core::Cq15::ZERO; 1 << 16];
    let short = {
        let mut g = f.clone();
        g.layers.truncate(1);
        g
    };
    assert!(short.check().is_err());
    assert!(mdrone_core::estimators::Learned::new(&radar, &p, &blob[..20], storage).is_err());
}

#[cfg(feature = "train")]
#[test]
fn the_mirror_is_an_involution_that_negates_x_and_u() {
    use mdrone_core::estimators::learned::{Candidate, CURRENT_LEN, PAST_LEN};
    let x = inputs(1, 4)[0];
    let c = Candidate {
        range_m: 2.0,
        u: 0.3,
        w: -0.1,
        snr_db: 20.0,
    };
    let t = [0.6, 1.8, -0.2];
    let (m, mc, mt) = mirror(&x, &c, t);
    assert_ne!(m, x);
    assert_eq!((mc.u, mc.w, mc.range_m), (-0.3, -0.1, 2.0));
    assert_eq!(mt, [-0.6, 1.8, -0.2]);
    // The centre azimuth column stays, the displacement in u of every past frame flips.
    assert_eq!(m[3], x[3]);
    assert_eq!(m[CURRENT_LEN + 2], x[CURRENT_LEN + 2].saturating_neg());
    assert_eq!(m[CURRENT_LEN + PAST_LEN + 1], x[CURRENT_LEN + PAST_LEN + 1]);
    let (back, bc, bt) = mirror(&m, &mc, mt);
    assert_eq!(back, x);
    assert_eq!((bc, bt), (c, t));
}

#[cfg(feature = "train")]
fn tiny() -> Vec<super::data::Sequence> {
    let spec = DatasetSpec {
        sequences: 3,
        seconds: 2.5,
        ..DatasetSpec::default()
    };
    let dir = std::env::temp_dir().join(format!("mdrone-learned-tiny-{}", std::process::id()));
    let d = split_data(&spec, Some(Split::Train), 32, &dir).unwrap();
    // Read back from the cache: the same frames.
    assert_eq!(split_data(&spec, Some(Split::Train), 32, &dir).unwrap(), d);
    std::fs::remove_dir_all(&dir).ok();
    d
}

#[cfg(feature = "train")]
#[test]
fn training_on_a_tiny_split_lowers_the_loss_and_resumes() {
    let data = tiny();
    assert_eq!(data.len(), 3);
    assert!(data.iter().all(|s| s.len() == 25));
    let (tr, val) = data.split_at(2);
    let out = std::env::temp_dir().join(format!("mdrone-learned-train-{}", std::process::id()));
    std::fs::remove_dir_all(&out).ok();
    let cfg = |epochs| TrainConfig {
        epochs,
        batch: 8,
        lr: 3e-3,
        seed: 1,
        hidden: vec![32, 16],
        history: 3,
        cross: true,
        track: true,
        mirror: true,
        az_fft: 32,
        confidence_weight: 0.5,
        max_error_cm: 25.0,
        choice: super::score::Choice::Predicted,
        out: out.clone(),
    };
    let first = train(&cfg(3), tr, val, false).unwrap();
    assert_eq!(first.len(), 3);
    assert!(
        first[2].train_loss_m < first[0].train_loss_m,
        "the training loss does not fall: {first:?}"
    );
    let resumed = train(&cfg(5), tr, val, true).unwrap();
    assert_eq!(resumed.len(), 5, "resumed after epoch 3, ran 4 and 5");
    for (a, b) in first.iter().zip(&resumed) {
        assert_eq!((a.epoch, a.train_loss_m), (b.epoch, b.train_loss_m));
    }
    // A checkpoint of other settings is refused, not silently mixed in.
    let mut other = cfg(6);
    other.hidden = vec![8];
    assert!(train(&other, tr, val, true).is_err());
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn the_shipped_model_is_within_1_cm_of_its_f32_source_and_beats_its_candidates() {
    let m = LearnedModel::shipped();
    let f = m.float.expect("models/learned.json parses");
    let q = Mlp::parse(m.blob).expect("models/learned.mdln parses");
    assert_eq!(q.settings.az_fft as usize, f.az_fft);
    assert_eq!(q.settings.history as usize, f.history);
    // Two short validation sequences the training never saw.
    let spec = DatasetSpec {
        sequences: 20,
        seconds: 5.0,
        ..DatasetSpec::default()
    };
    let dir = std::env::temp_dir().join(format!("mdrone-learned-shipped-{}", std::process::id()));
    let val = split_data(&spec, Some(Split::Validation), f.az_fft, &dir).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    let (fe, qe, ce) = (
        mean_error_cm(f, &val),
        int8_error_cm(m.blob, &val, super::score::Choice::Predicted).unwrap(),
        candidate_error_cm(&val),
    );
    assert!((fe - qe).abs() <= 1.0, "f32 {fe:.2} cm, int8 {qe:.2} cm");
    assert!(qe < ce, "int8 {qe:.2} cm, its candidates {ce:.2} cm");
}
