//! The JSON sidecar `<prefix>.json` that describes a capture: radar configuration, IQ order,
//! the `.bin` files, frame count and provenance.
//!
//! ```json
//! {
//!   "schema": "mdrone-capture",
//!   "schema_version": 1,
//!   "source": "mdrone sim, scenario hover-01",
//!   "seed": 42,
//!   "radar": {
//!     "profile": { "start_freq_ghz": 60.0, "idle_time_us": 7.0, "adc_start_time_us": 3.0,
//!                  "ramp_end_time_us": 24.0, "tx_out_power": 0, "tx_phase_shifter": 0,
//!                  "freq_slope_mhz_us": 166.0, "tx_start_time_us": 1.0,
//!                  "num_adc_samples": 256, "sample_rate_ksps": 12500.0,
//!                  "hpf1_code": 0, "hpf2_code": 0, "rx_gain": 30 },
//!     "tx_order": [0, 2, 1], "num_tx": 3, "rx_mask": 15, "num_loops": 32,
//!     "frame_period_ms": 100.0, "num_frames": 0, "array": "iwr6843isk"
//!   },
//!   "iq_swap": false,
//!   "format": "raw",
//!   "frame_bytes": 393216,
//!   "num_frames": 600,
//!   "max_file_bytes": 1073741824,
//!   "files": [ { "name": "adc_data_Raw_0.bin", "bytes": 235929600 } ],
//!   "truth": "adc_data_truth.csv",
//!   "frame_times": "adc_data_frames.csv"
//! }
//! ```
//!
//! Required: `schema`, `schema_version`, `radar` (every field), `files`. The others may be
//! left out of a hand-written sidecar for a real recording: `iq_swap` defaults to `false` (the
//! mmWave Studio order), `format` is detected, `num_frames` follows from the file sizes, and
//! `bytes` / `frame_bytes`, when given, are checked. Unknown fields are rejected inside `radar`
//! (a typo there would silently change the data's meaning) and allowed at the top level.

use std::path::Path;

use mdrone_core::radar::{ArrayKind, Profile, RadarConfig};
use serde::{Deserialize, Serialize};

use super::CaptureError;

/// Value of the `schema` field.
pub const SCHEMA: &str = "mdrone-capture";
/// The schema version this code writes and reads.
pub const SCHEMA_VERSION: u32 = 1;

/// How the `.bin` stream stores the ADC bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StreamFormat {
    /// Payload only (the DCA1000's default inline build; what mdrone writes).
    Raw,
    /// `POST_PROCESSING` build: a 14-byte header before every UDP packet.
    Headered,
}

/// One `.bin` file of the capture.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SidecarFile {
    /// File name, in the sidecar's directory.
    pub name: String,
    /// Size in bytes, when known (checked on reading).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bytes: Option<u64>,
}

/// The capture sidecar (schema version [`SCHEMA_VERSION`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sidecar {
    /// Always [`SCHEMA`].
    pub schema: String,
    /// Always [`SCHEMA_VERSION`] for this code.
    pub schema_version: u32,
    /// Free-form provenance: simulator scenario, lab, date, operator, …
    #[serde(default)]
    pub source: String,
    /// Seed of the simulated sequence, if simulated.
    #[serde(default)]
    pub seed: Option<u64>,
    /// The radar configuration the capture was made with.
    #[serde(with = "radar_json")]
    pub radar: RadarConfig,
    /// Whether the 2-lane groups are `[Q Q I I]` (see [`super::dca1000`]).
    #[serde(default)]
    pub iq_swap: bool,
    /// Stream format; detected when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub format: Option<StreamFormat>,
    /// Bytes of one frame (redundant, checked against `radar`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame_bytes: Option<u64>,
    /// Frames recorded; derived from the file sizes when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub num_frames: Option<u64>,
    /// File split size the capture was written with.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_file_bytes: Option<u64>,
    /// The `.bin` files in stream order.
    pub files: Vec<SidecarFile>,
    /// Ground-truth CSV file name, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<String>,
    /// Frame-timestamp CSV file name, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame_times: Option<String>,
}

impl Sidecar {
    /// A sidecar for `radar` with no files yet.
    pub fn new(radar: RadarConfig) -> Self {
        Self {
            schema: SCHEMA.to_string(),
            schema_version: SCHEMA_VERSION,
            source: String::new(),
            seed: None,
            radar,
            iq_swap: false,
            format: Some(StreamFormat::Raw),
            frame_bytes: None,
            num_frames: None,
            max_file_bytes: None,
            files: Vec::new(),
            truth: None,
            frame_times: None,
        }
    }

    /// The sidecar as pretty-printed JSON.
    pub fn to_json(&self) -> String {
        // Serialising plain data with string keys cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_default() + "\n"
    }

    /// Parse and check a sidecar; `path` names it in errors.
    ///
    /// Errors: invalid JSON or a field of the wrong type or missing (named by its path, e.g.
    /// `radar.profile.num_adc_samples`), another schema, another schema version, a radar
    /// configuration that [`RadarConfig::validate`] rejects, a `frame_bytes` that does not match
    /// it, file names that are not plain names in the sidecar's directory.
    pub fn from_json(path: &Path, text: &str) -> Result<Self, CaptureError> {
        let field = |field: &str, message: String| CaptureError::SidecarField {
            path: path.to_path_buf(),
            field: field.to_string(),
            message,
        };
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| CaptureError::Sidecar {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        let Some(obj) = value.as_object() else {
            return Err(field("(top level)", "is not a JSON object".into()));
        };
        match obj.get("schema") {
            Some(serde_json::Value::String(s)) if s == SCHEMA => {}
            Some(other) => {
                return Err(field(
                    "schema",
                    format!("is {other}, expected \"{SCHEMA}\""),
                ));
            }
            None => {
                return Err(field(
                    "schema",
                    format!("is missing, expected \"{SCHEMA}\""),
                ))
            }
        }
        match obj.get("schema_version") {
            Some(v) if v.as_u64() == Some(u64::from(SCHEMA_VERSION)) => {}
            Some(v) => {
                return Err(CaptureError::UnsupportedSchema {
                    path: path.to_path_buf(),
                    found: v.to_string(),
                    supported: SCHEMA_VERSION,
                })
            }
            None => {
                return Err(field(
                    "schema_version",
                    format!("is missing, expected {SCHEMA_VERSION}"),
                ))
            }
        }
        let mut de = serde_json::Deserializer::from_str(text);
        let sidecar: Sidecar = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            let at = e.path().to_string();
            field(&at, e.into_inner().to_string())
        })?;

        if let Err(e) = sidecar.radar.validate() {
            return Err(field("radar", format!("rejected: {e}")));
        }
        if let Some(fb) = sidecar.frame_bytes {
            let expected = sidecar.radar.frame_bytes() as u64;
            if fb != expected {
                return Err(field(
                    "frame_bytes",
                    format!("is {fb}, but the radar configuration gives {expected}"),
                ));
            }
        }
        for (i, f) in sidecar.files.iter().enumerate() {
            if !is_plain_name(&f.name) {
                return Err(field(
                    &format!("files[{i}].name"),
                    format!(
                        "`{}` must be a file name in the sidecar's directory",
                        f.name
                    ),
                ));
            }
        }
        for (name, v) in [
            ("truth", &sidecar.truth),
            ("frame_times", &sidecar.frame_times),
        ] {
            if let Some(n) = v {
                if !is_plain_name(n) {
                    return Err(field(
                        name,
                        format!("`{n}` must be a file name in the sidecar's directory"),
                    ));
                }
            }
        }
        if sidecar.max_file_bytes == Some(0) {
            return Err(field("max_file_bytes", "must be at least 1".into()));
        }
        Ok(sidecar)
    }

    /// Read and check a sidecar file.
    pub fn load(path: &Path) -> Result<Self, CaptureError> {
        let text = std::fs::read_to_string(path).map_err(|e| CaptureError::io(path, e))?;
        Self::from_json(path, &text)
    }
}

/// Check [`Sidecar::from_json`]'s contract on `text` (used by the `sidecar` fuzz target and by
/// `host/tests/random_input.rs`); `Err` says what broke. An error is clear: a sidecar error
/// ([`CaptureError::Sidecar`], [`CaptureError::SidecarField`] with a field path, or
/// [`CaptureError::UnsupportedSchema`]) whose message starts with the file and says more. An
/// accepted sidecar writes ([`Sidecar::to_json`]) and reads back to the same value.
pub fn check_contract(path: &Path, text: &str) -> Result<(), String> {
    match Sidecar::from_json(path, text) {
        Err(e) => {
            let msg = e.to_string();
            let prefix = format!("{}: ", path.display());
            let (p, detail) = match &e {
                CaptureError::Sidecar { path, message } => (path, message.clone()),
                CaptureError::SidecarField {
                    path,
                    field,
                    message,
                } if !field.is_empty() => (path, message.clone()),
                CaptureError::UnsupportedSchema { path, found, .. } => (path, found.clone()),
                other => return Err(format!("not a sidecar error: {other:?}")),
            };
            if p != path || !msg.starts_with(&prefix) || detail.is_empty() {
                return Err(format!("unclear error `{msg}`"));
            }
            Ok(())
        }
        Ok(s) => match Sidecar::from_json(path, &s.to_json()) {
            Ok(back) if back == s => Ok(()),
            Ok(back) => Err(format!("round trip changed {s:?} into {back:?}")),
            Err(e) => Err(format!("its own JSON is refused: {e}\n{}", s.to_json())),
        },
    }
}

/// A bare file name: no directory part, not `.`/`..`, not empty.
fn is_plain_name(name: &str) -> bool {
    !name.is_empty()
        && name != "."
        && name != ".."
        && !name.contains(['/', '\\'])
        && !name.contains('\0')
        && !name.contains(':')
}

/// (De)serialisation of [`RadarConfig`] (which is `no_std` and has no serde) through mirror
/// types with the same field names.
mod radar_json {
    use super::*;
    use serde::{Deserializer, Serializer};

    #[derive(Serialize, Deserialize)]
    #[serde(rename_all = "lowercase")]
    enum ArrayJson {
        Iwr6843isk,
        Iwr6843aop,
    }

    #[derive(Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct ProfileJson {
        start_freq_ghz: f64,
        idle_time_us: f64,
        adc_start_time_us: f64,
        ramp_end_time_us: f64,
        tx_out_power: u32,
        tx_phase_shifter: u32,
        freq_slope_mhz_us: f64,
        tx_start_time_us: f64,
        num_adc_samples: u16,
        sample_rate_ksps: f64,
        hpf1_code: u8,
        hpf2_code: u8,
        rx_gain: u16,
    }

    #[derive(Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct RadarJson {
        profile: ProfileJson,
        tx_order: [u8; 3],
        num_tx: u8,
        rx_mask: u8,
        num_loops: u16,
        frame_period_ms: f64,
        num_frames: u32,
        array: ArrayJson,
    }

    pub(super) fn serialize<S: Serializer>(c: &RadarConfig, s: S) -> Result<S::Ok, S::Error> {
        let p = &c.profile;
        RadarJson {
            profile: ProfileJson {
                start_freq_ghz: p.start_freq_ghz,
                idle_time_us: p.idle_time_us,
                adc_start_time_us: p.adc_start_time_us,
                ramp_end_time_us: p.ramp_end_time_us,
                tx_out_power: p.tx_out_power,
                tx_phase_shifter: p.tx_phase_shifter,
                freq_slope_mhz_us: p.freq_slope_mhz_us,
                tx_start_time_us: p.tx_start_time_us,
                num_adc_samples: p.num_adc_samples,
                sample_rate_ksps: p.sample_rate_ksps,
                hpf1_code: p.hpf1_code,
                hpf2_code: p.hpf2_code,
                rx_gain: p.rx_gain,
            },
            tx_order: c.tx_order,
            num_tx: c.num_tx,
            rx_mask: c.rx_mask,
            num_loops: c.num_loops,
            frame_period_ms: c.frame_period_ms,
            num_frames: c.num_frames,
            array: match c.array {
                ArrayKind::Iwr6843Isk => ArrayJson::Iwr6843isk,
                ArrayKind::Iwr6843Aop => ArrayJson::Iwr6843aop,
            },
        }
        .serialize(s)
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<RadarConfig, D::Error> {
        let r = RadarJson::deserialize(d)?;
        let p = r.profile;
        Ok(RadarConfig {
            profile: Profile {
                start_freq_ghz: p.start_freq_ghz,
                idle_time_us: p.idle_time_us,
                adc_start_time_us: p.adc_start_time_us,
                ramp_end_time_us: p.ramp_end_time_us,
                tx_out_power: p.tx_out_power,
                tx_phase_shifter: p.tx_phase_shifter,
                freq_slope_mhz_us: p.freq_slope_mhz_us,
                tx_start_time_us: p.tx_start_time_us,
                num_adc_samples: p.num_adc_samples,
                sample_rate_ksps: p.sample_rate_ksps,
                hpf1_code: p.hpf1_code,
                hpf2_code: p.hpf2_code,
                rx_gain: p.rx_gain,
            },
            tx_order: r.tx_order,
            num_tx: r.num_tx,
            rx_mask: r.rx_mask,
            num_loops: r.num_loops,
            frame_period_ms: r.frame_period_ms,
            num_frames: r.num_frames,
            array: match r.array {
                ArrayJson::Iwr6843isk => ArrayKind::Iwr6843Isk,
                ArrayJson::Iwr6843aop => ArrayKind::Iwr6843Aop,
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Sidecar {
        let mut s = Sidecar::new(RadarConfig::ISK_3D);
        s.source = "test".into();
        s.seed = Some(7);
        s.frame_bytes = Some(RadarConfig::ISK_3D.frame_bytes() as u64);
        s.num_frames = Some(2);
        s.files.push(SidecarFile {
            name: "a_Raw_0.bin".into(),
            bytes: Some(2 * 393_216),
        });
        s
    }

    fn err(text: &str) -> CaptureError {
        Sidecar::from_json(Path::new("cap.json"), text).unwrap_err()
    }

    #[test]
    fn json_round_trip_all_fields() {
        for radar in [RadarConfig::ISK_3D, RadarConfig::AOP_3D] {
            let mut s = sample();
            s.radar = radar;
            s.radar.profile.freq_slope_mhz_us = 29.982;
            s.radar.frame_period_ms = 100.0 / 3.0;
            s.frame_bytes = Some(radar.frame_bytes() as u64);
            s.truth = Some("a_truth.csv".into());
            let text = s.to_json();
            assert!(text.contains("\"array\": \"iwr6843"));
            assert_eq!(Sidecar::from_json(Path::new("x.json"), &text).unwrap(), s);
        }
    }

    #[test]
    fn errors_name_the_field() {
        let good = sample().to_json();
        let e = err(&good.replace("\"num_loops\": 32", "\"num_loops\": \"32\""));
        assert!(
            matches!(&e, CaptureError::SidecarField { field, .. } if field == "radar.num_loops"),
            "{e}"
        );
        assert!(
            e.to_string()
                .starts_with("cap.json: field `radar.num_loops`:"),
            "{e}"
        );
        let e = err(&good.replace("\"num_adc_samples\": 256,", ""));
        assert!(e.to_string().contains("num_adc_samples"), "{e}");
        let e = err(&good.replace("\"num_loops\"", "\"num_lops\""));
        assert!(e.to_string().contains("num_lops"), "{e}");
        let e = err(&good.replace("iwr6843isk", "iwr1443"));
        assert!(e.to_string().contains("radar.array"), "{e}");
        let e = err(&good.replace("\"num_loops\": 32", "\"num_loops\": 1"));
        assert!(
            e.to_string().contains("field `radar`: rejected: 1 loops"),
            "{e}"
        );
        let e = err(&good.replace("393216", "393215"));
        assert!(e.to_string().contains("frame_bytes"), "{e}");
        let e = err(&good.replace("a_Raw_0.bin", "../a_Raw_0.bin"));
        assert!(e.to_string().contains("files[0].name"), "{e}");
        let e = err(&good[..good.len() / 2]);
        assert!(matches!(e, CaptureError::Sidecar { .. }), "{e}");
        let e = err("[1, 2]");
        assert!(e.to_string().contains("not a JSON object"), "{e}");
        let e = err(&good.replace("mdrone-capture", "other"));
        assert!(e.to_string().contains("field `schema`"), "{e}");
    }

    #[test]
    fn unsupported_schema_version() {
        let good = sample().to_json();
        let e = err(&good.replace("\"schema_version\": 1", "\"schema_version\": 2"));
        assert!(
            matches!(e, CaptureError::UnsupportedSchema { supported: 1, .. }),
            "{e}"
        );
        assert!(e.to_string().contains("schema version 2"), "{e}");
        let e = err(&good.replace("\"schema_version\": 1,", ""));
        assert!(e.to_string().contains("schema_version"), "{e}");
    }

    #[test]
    fn optional_fields_may_be_absent() {
        let good = sample().to_json();
        let v: serde_json::Value = serde_json::from_str(&good).unwrap();
        let mut o = v.as_object().unwrap().clone();
        for k in [
            "source",
            "seed",
            "iq_swap",
            "format",
            "frame_bytes",
            "num_frames",
            "max_file_bytes",
        ] {
            o.remove(k);
        }
        o.insert("notes".into(), "top-level extras are allowed".into());
        let s = Sidecar::from_json(
            Path::new("x.json"),
            &serde_json::Value::Object(o).to_string(),
        )
        .unwrap();
        assert!(!s.iq_swap);
        assert_eq!((s.format, s.num_frames, s.seed), (None, None, None));
    }
}
