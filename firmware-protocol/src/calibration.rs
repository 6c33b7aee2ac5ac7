//! Conversion between ADC counts and sensor displacement in millimetres.
//!
//! Two linear maps: counts → sensor volts (ADC resolution and the voltage
//! that gives the full-scale count, which includes any input divider in front
//! of a 3.3 V ADC) and volts → mm (the sensor's analog scale and the voltage
//! of its measuring centre). Only `f32` multiply/add, so it runs on an FPU
//! microcontroller without libm; the inverse is there for a simulated device.

/// Linear counts ↔ volts ↔ mm map of one channel.
///
/// Displacement is positive where the sensor's analog output rises (for the
/// HG-C series in its factory analog setting, towards the far end of the
/// measuring range); 0 mm is the measuring centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    /// Full-scale ADC count, `2^adc_bits - 1`.
    pub max_count: u16,
    /// Sensor output voltage that gives `max_count`.
    pub full_scale_volts: f32,
    /// Sensor scale in mm per volt.
    pub mm_per_volt: f32,
    /// Sensor output voltage at 0 mm displacement.
    pub zero_volts: f32,
}

impl Calibration {
    /// A channel with an `adc_bits` ADC (clamped to 1..=16) whose full-scale
    /// count corresponds to `full_scale_volts` at the sensor output, and a
    /// sensor with `mm_per_volt` whose 0 mm is at `zero_volts`.
    ///
    /// Follows the common datasheet convention `V = count × V_fs / (2^bits − 1)`,
    /// so count 0 and the full-scale count map exactly to 0 V and `V_fs`.
    pub const fn new(
        adc_bits: u8,
        full_scale_volts: f32,
        mm_per_volt: f32,
        zero_volts: f32,
    ) -> Self {
        let bits = if adc_bits == 0 {
            1
        } else if adc_bits > 16 {
            16
        } else {
            adc_bits
        };
        Self {
            max_count: ((1u32 << bits) - 1) as u16,
            full_scale_volts,
            mm_per_volt,
            zero_volts,
        }
    }

    /// Panasonic HG-C1030 (30 mm ± 5 mm, analog 0–5 V): 2 mm/V, measuring
    /// centre at 2.5 V, on an `adc_bits` ADC whose full scale is
    /// `full_scale_volts` of sensor output.
    pub const fn hg_c1030(adc_bits: u8, full_scale_volts: f32) -> Self {
        Self::new(adc_bits, full_scale_volts, 2.0, 2.5)
    }

    /// HG-C1030 on a 12-bit ADC scaled so that 5 V is full scale: the
    /// gateway's reference configuration.
    pub const fn hg_c1030_default() -> Self {
        Self::hg_c1030(12, 5.0)
    }

    /// Panasonic HG-C1100 (100 mm ± 35 mm, analog 0–5 V), the heap gauge:
    /// 14 mm/V, measuring centre at 2.5 V.
    pub const fn hg_c1100(adc_bits: u8, full_scale_volts: f32) -> Self {
        Self::new(adc_bits, full_scale_volts, 14.0, 2.5)
    }

    /// The same map with 0 mm moved to the reading `counts` (a host-side tare).
    pub fn zeroed_at(self, counts: u16) -> Self {
        Self {
            zero_volts: self.counts_to_volts(counts),
            ..self
        }
    }

    /// Sensor volts for an ADC reading.
    pub fn counts_to_volts(&self, counts: u16) -> f32 {
        f32::from(counts) * self.full_scale_volts / f32::from(self.max_count)
    }

    /// Nearest ADC reading for a sensor voltage, clamped to the ADC range
    /// (NaN gives 0).
    pub fn volts_to_counts(&self, volts: f32) -> u16 {
        let max = f32::from(self.max_count);
        let counts = volts / self.full_scale_volts * max;
        // `as` saturates and maps NaN to 0; +0.5 rounds the non-negative value.
        let clamped = if counts > max { max } else { counts };
        (clamped + 0.5) as u16
    }

    /// Displacement in mm for a sensor voltage.
    pub fn volts_to_mm(&self, volts: f32) -> f32 {
        (volts - self.zero_volts) * self.mm_per_volt
    }

    /// Sensor voltage for a displacement in mm.
    pub fn mm_to_volts(&self, mm: f32) -> f32 {
        mm / self.mm_per_volt + self.zero_volts
    }

    /// Displacement in mm for an ADC reading.
    pub fn counts_to_mm(&self, counts: u16) -> f32 {
        self.volts_to_mm(self.counts_to_volts(counts))
    }

    /// Nearest ADC reading for a displacement, clamped to the ADC range (what
    /// a simulated gateway sends).
    pub fn mm_to_counts(&self, mm: f32) -> u16 {
        self.volts_to_counts(self.mm_to_volts(mm))
    }

    /// Displacement at count 0 and at the full-scale count.
    pub fn range_mm(&self) -> (f32, f32) {
        (self.counts_to_mm(0), self.counts_to_mm(self.max_count))
    }

    /// Displacement of one ADC count (the resolution), in mm.
    pub fn mm_per_count(&self) -> f32 {
        self.full_scale_volts / f32::from(self.max_count) * self.mm_per_volt
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f32, b: f32, tol: f32) -> bool {
        let d = a - b;
        d <= tol && -d <= tol
    }

    #[test]
    fn hg_c1030_voltages() {
        let c = Calibration::hg_c1030_default();
        assert_eq!(c.max_count, 4095);
        assert!(close(c.volts_to_mm(2.5), 0.0, 1e-6));
        assert!(close(c.volts_to_mm(0.0), -5.0, 1e-6));
        assert!(close(c.volts_to_mm(5.0), 5.0, 1e-6));
        assert!(close(c.mm_to_volts(-5.0), 0.0, 1e-6));
        assert!(close(c.mm_to_volts(1.0), 3.0, 1e-6));
    }

    #[test]
    fn hg_c1030_counts() {
        let c = Calibration::hg_c1030_default();
        assert!(close(c.counts_to_mm(0), -5.0, 1e-6));
        assert!(close(c.counts_to_mm(4095), 5.0, 1e-5));
        assert!(close(c.counts_to_mm(2048), 10.0 / 4095.0 * 0.5, 1e-5));
        assert_eq!(c.mm_to_counts(0.0), 2048); // 2047.5 rounds up
        assert_eq!(c.mm_to_counts(-5.0), 0);
        assert_eq!(c.mm_to_counts(5.0), 4095);
        assert_eq!(c.mm_to_counts(-9.0), 0);
        assert_eq!(c.mm_to_counts(9.0), 4095);
        assert_eq!(c.mm_to_counts(f32::NAN), 0);
        assert!(close(c.mm_per_count(), 10.0 / 4095.0, 1e-7));
        let (lo, hi) = c.range_mm();
        assert!(close(lo, -5.0, 1e-6) && close(hi, 5.0, 1e-5));
    }

    #[test]
    fn round_trip_every_count() {
        for cal in [
            Calibration::hg_c1030_default(),
            Calibration::hg_c1030(16, 5.0),
            Calibration::hg_c1100(12, 5.0),
            Calibration::hg_c1030(12, 3.3 * 5.0 / 3.3),
        ] {
            for counts in 0..=cal.max_count {
                assert_eq!(
                    cal.mm_to_counts(cal.counts_to_mm(counts)),
                    counts,
                    "{cal:?}"
                );
            }
        }
    }

    #[test]
    fn bits_are_clamped() {
        assert_eq!(Calibration::new(0, 5.0, 2.0, 2.5).max_count, 1);
        assert_eq!(Calibration::new(24, 5.0, 2.0, 2.5).max_count, u16::MAX);
    }

    #[test]
    fn host_tare() {
        let c = Calibration::hg_c1030_default().zeroed_at(3000);
        assert!(close(c.counts_to_mm(3000), 0.0, 1e-6));
        assert_eq!(c.mm_to_counts(0.0), 3000);
    }

    #[test]
    fn heap_gauge_range() {
        let (lo, hi) = Calibration::hg_c1100(12, 5.0).range_mm();
        assert!(close(lo, -35.0, 1e-5) && close(hi, 35.0, 1e-4));
    }
}
