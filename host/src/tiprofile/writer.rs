//! The writer: a radar configuration as a `.cfg` that TI's demo and mmWave Studio accept.

use super::*;

// ---------------------------------------------------------------------------------------------
// Writer

/// `x` with `decimals` digits after the point, trailing zeros removed.
pub(super) fn trimmed(x: f64, decimals: usize) -> String {
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Write `cfg` as a complete `.cfg` for TI's xwr68xx OOB demo, streaming raw ADC data over
/// LVDS to the DCA1000 (`lvdsStreamCfg -1 0 1 0`), with the derived quantities as comments.
///
/// The processing commands the demo insists on before `sensorStart` (`guiMonitor`, `cfarCfg`,
/// `calibData`, …) get the values of TI's SDK profiles; they do not affect the raw data. The
/// result parses back to `cfg` with [`parse_cfg`] (for the same [`ArrayKind`]) whenever `cfg`
/// is valid and its unused `tx_order` slots are 0, which is what [`parse_cfg`] produces. The
/// demo's own limits (e.g. on the number of loops for its Doppler FFT) still apply.
pub fn to_cfg(cfg: &RadarConfig) -> String {
    let p = &cfg.profile;
    let slots = cfg.tx_slots();
    let tx_ids = &cfg.tx_order[..slots];
    let tx_mask = tx_ids.iter().fold(0u32, |m, &t| {
        m | 1u32.checked_shl(u32::from(t)).unwrap_or(0)
    });
    let tx_names: Vec<String> = tx_ids
        .iter()
        .map(|t| format!("TX{}", u32::from(*t) + 1))
        .collect();
    let board = match cfg.array {
        ArrayKind::Iwr6843Isk => "IWR6843ISK",
        ArrayKind::Iwr6843Aop => "IWR6843AOP",
    };
    let us = |s: f64| trimmed(s * 1e6, 3);
    let lambda = cfg.wavelength_m();

    let mut s = String::new();
    let mut w = |line: String| {
        s.push_str(&line);
        s.push('\n');
    };
    w(format!(
        "% mdrone radar profile for the {board}: TI mmWave SDK CLI commands (xwr68xx OOB demo)"
    ));
    w(format!(
        "% {} chirps per loop ({}), {} loops, {} ms frame period ({} Hz), {} frames (0 = infinite)",
        slots,
        tx_names.join(" -> "),
        cfg.num_loops,
        p_fmt(cfg.frame_period_ms),
        trimmed(1e3 / cfg.frame_period_ms, 3),
        cfg.num_frames
    ));
    if *cfg == RadarConfig::ISK_3D {
        w("% = TI's mmWave SDK IWR6843ISK 3-D profile (profile_3d), mdrone's default".into());
    } else if *cfg == RadarConfig::AOP_3D {
        w("% = TI's mmWave SDK 3-D profile with the IWR6843AOP's TX order TX1, TX2, TX3".into());
    }
    w("%".into());
    w("% Derived quantities:".into());
    w(format!(
        "%   chirp period (idle + ramp)   {} us; one TDM loop of {} TX: {} us",
        us(cfg.chirp_period_s()),
        slots,
        us(cfg.loop_period_s())
    ));
    w(format!(
        "%   ADC window                   {} samples at {} Msps = {} us, from {} us after ramp start",
        cfg.samples(),
        trimmed(cfg.sample_rate_hz() / 1e6, 4),
        us(cfg.adc_window_s()),
        p_fmt(p.adc_start_time_us)
    ));
    w(format!(
        "%   sampled bandwidth            {} MHz/us x {} us = {:.3} GHz",
        p_fmt(p.freq_slope_mhz_us),
        us(cfg.adc_window_s()),
        cfg.sampled_bandwidth_hz() / 1e9
    ));
    w(format!(
        "%   centre of the sampled sweep  {:.3} GHz (lambda = {:.3} mm)",
        cfg.center_freq_hz() / 1e9,
        lambda * 1e3
    ));
    w(format!(
        "%   range resolution (bin)       c / 2B = {:.2} cm",
        cfg.range_resolution_m() * 100.0
    ));
    w(format!(
        "%   max range (complex ADC)      fs c / 2S = {:.2} m",
        cfg.max_range_m()
    ));
    w(format!(
        "%   max unambiguous velocity     lambda / (4 x {} us) = +-{:.2} m/s",
        us(cfg.loop_period_s()),
        cfg.max_velocity_m_s()
    ));
    w(format!(
        "%   velocity resolution          lambda / (2 x {} x {} us) = {:.2} m/s",
        cfg.num_loops,
        us(cfg.loop_period_s()),
        cfg.velocity_resolution_m_s()
    ));
    w(format!(
        "%   active frame time            {:.2} ms of the {} ms period",
        cfg.frame_active_s() * 1e3,
        p_fmt(cfg.frame_period_ms)
    ));
    w(format!("%   (c = {SPEED_OF_LIGHT_M_S} m/s)"));
    w("%".into());
    w("sensorStop".into());
    w("flushCfg".into());
    w("dfeDataOutputMode 1".into());
    w(format!("channelCfg {} {tx_mask} 0", cfg.rx_mask));
    w("adcCfg 2 1".into());
    w("adcbufCfg -1 0 1 1 1".into());
    w(format!(
        "profileCfg 0 {} {} {} {} {} {} {} {} {} {} {} {} {}",
        p_fmt(p.start_freq_ghz),
        p_fmt(p.idle_time_us),
        p_fmt(p.adc_start_time_us),
        p_fmt(p.ramp_end_time_us),
        p.tx_out_power,
        p.tx_phase_shifter,
        p_fmt(p.freq_slope_mhz_us),
        p_fmt(p.tx_start_time_us),
        p.num_adc_samples,
        p_fmt(p.sample_rate_ksps),
        p.hpf1_code,
        p.hpf2_code,
        p.rx_gain
    ));
    for (i, &t) in tx_ids.iter().enumerate() {
        let mask = 1u32.checked_shl(u32::from(t)).unwrap_or(0);
        w(format!("% chirp {i}: TX{}", u32::from(t) + 1));
        w(format!("chirpCfg {i} {i} 0 0 0 0 0 {mask}"));
    }
    w(format!(
        "frameCfg 0 {} {} {} {} 1 0",
        slots.saturating_sub(1),
        cfg.num_loops,
        cfg.num_frames,
        p_fmt(cfg.frame_period_ms)
    ));
    w("lowPower 0 0".into());
    w(
        "% Processing settings of TI's SDK profiles (required by the demo, unused by mdrone):"
            .into(),
    );
    w("guiMonitor -1 1 1 0 0 0 1".into());
    w("cfarCfg -1 0 2 8 4 3 0 15 1".into());
    w("cfarCfg -1 1 0 4 2 3 1 15 1".into());
    w("multiObjBeamForming -1 1 0.5".into());
    w("clutterRemoval -1 0".into());
    w("calibDcRangeSig -1 0 -5 8 256".into());
    w("extendedMaxVelocity -1 0".into());
    w("% Raw ADC data over LVDS to the DCA1000, no HSI header:".into());
    w("lvdsStreamCfg -1 0 1 0".into());
    w(format!(
        "compRangeBiasAndRxChanPhase 0.0{}",
        " 1 0".repeat(mdrone_core::radar::MAX_VIRTUAL)
    ));
    w("measureRangeBiasAndRxChanPhase 0 1.5 0.2".into());
    w("CQRxSatMonitor 0 3 5 121 0".into());
    w("CQSigImgMonitor 0 127 4".into());
    w("analogMonitor 0 0".into());
    w("aoaFovCfg -1 -90 90 -90 90".into());
    w(format!("cfarFovCfg -1 0 0 {:.2}", cfg.max_range_m()));
    let v = cfg.max_velocity_m_s();
    w(format!("cfarFovCfg -1 1 {:.2} {:.2}", -v, v));
    w("calibData 0 0 0".into());
    w("sensorStart".into());
    s
}

/// A profile value as written in the `.cfg`: the shortest decimal that parses back exactly.
pub(super) fn p_fmt(x: f64) -> String {
    format!("{x}")
}
