//! The CIE standard clear and overcast skies, as Radiance's `gensky` writes them
//! for its `skybright.cal` (Radiance 6.1a; gensky's −ang form, zenith radiance
//! given with −b), turned to this project's +Y up.
//!
//! With D the direction (D_y its height), γ its angle to the sun and s_y the sun's
//! height:
//! - clear: L = L_z (0.91 + 10 e^(−3γ) + 0.45 cos²γ) (1 − e^(−0.32/D_y)) / F₂,
//!   the last factor 1 where D_y ≤ 0.01, and
//!   F₂ = 0.274 (0.91 + 10 e^(−3(π/2 − alt)) + 0.45 s_y²) (alt the sun's altitude);
//! - overcast: L = L_z (1 + 2 D_y) / 3.
//!
//! Below the horizon the sky fades into the ground glow G over a few degrees:
//! L_sky(D) = (a·L + b·G)/(a + b), a = (D_y + 1.01)¹⁰, b = (D_y + 1.01)⁻¹⁰, with
//! G = ρ_g (E_h,sky + E_h,sun)/π the radiance of a Lambertian ground of reflectance
//! ρ_g under the sky's horizontal irradiance, E_h,sky = π L_z · N (gensky's
//! normalisation N: 7/9 overcast; clear, a polynomial fit in the altitude, below),
//! and E_h,sun the suns' horizontal irradiance (gensky's `+s` adds its sun's).
//! A clear sky's sun above 87° is lowered to 87°, as gensky does.

use glam::Vec3A;

/// Which CIE sky.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SkyKind {
    Clear,
    Overcast,
}

/// gensky's highest clear-sky sun, degrees.
pub const MAX_SUN_ALTITUDE_DEG: f32 = 87.0;

/// A CIE sky.
#[derive(Clone, Debug)]
pub struct CieSky {
    kind: SkyKind,
    /// Unit direction toward the sun (its altitude capped at 87° for a clear sky).
    sun: Vec3A,
    /// Zenith radiance L_z, W/sr/m².
    zenith: f32,
    /// 1/F₂ for a clear sky, 1 for overcast.
    norm: f32,
    /// Ground glow radiance G.
    ground: f32,
    /// RGB tint multiplying the (grey) sky.
    color: Vec3A,
    /// The ground reflectance ρ_g the ground glow came from.
    ground_reflectance: f32,
    /// The inputs, for the key.
    words: Vec<f32>,
}

impl CieSky {
    /// A sky of `kind` with its sun toward `sun` (unit; for a clear sky above the
    /// horizon), zenith radiance `zenith`, ground reflectance `ground_reflectance`,
    /// and `sun_horizontal`, the irradiance the scene's suns give a horizontal plane
    /// (their part of the ground glow).
    pub fn new(
        kind: SkyKind,
        sun: Vec3A,
        zenith: f32,
        ground_reflectance: f32,
        sun_horizontal: f32,
        color: Vec3A,
    ) -> Self {
        let mut sun = sun.normalize();
        let max_alt = MAX_SUN_ALTITUDE_DEG.to_radians();
        if kind == SkyKind::Clear && sun.y.asin() > max_alt {
            let h = Vec3A::new(sun.x, 0.0, sun.z).normalize_or(Vec3A::X);
            sun = h * max_alt.cos() + Vec3A::Y * max_alt.sin();
        }
        let alt = sun.y.clamp(-1.0, 1.0).asin() as f64;
        let (norm, n_h) = match kind {
            SkyKind::Overcast => (1.0, 0.777_778),
            SkyKind::Clear => {
                let f2 = 0.274
                    * (0.91
                        + 10.0 * (-3.0 * (std::f64::consts::FRAC_PI_2 - alt)).exp()
                        + 0.45 * (sun.y as f64).powi(2));
                (1.0 / f2, clear_normalisation(alt) / f2 / std::f64::consts::PI)
            }
        };
        let ground = ground_reflectance as f64 * (zenith as f64 * n_h + sun_horizontal as f64 / std::f64::consts::PI);
        let words = vec![
            kind as u8 as f32,
            sun.x,
            sun.y,
            sun.z,
            zenith,
            ground_reflectance,
            sun_horizontal,
            color.x,
            color.y,
            color.z,
        ];
        let ground = ground as f32;
        Self { kind, sun, zenith, norm: norm as f32, ground, color, ground_reflectance, words }
    }

    /// The sun direction the sky uses (after gensky's cap).
    pub fn sun(&self) -> Vec3A {
        self.sun
    }

    /// The same sky with its sun toward `sun` and the suns' horizontal irradiance
    /// `sun_horizontal` (a sun moved live).
    pub fn with_sun(&self, sun: Vec3A, sun_horizontal: f32) -> Self {
        Self::new(self.kind, sun, self.zenith, self.ground_reflectance, sun_horizontal, self.color)
    }

    /// The ground glow radiance G.
    pub fn ground(&self) -> f32 {
        self.ground
    }

    /// The sky's radiance from direction `d` (unit), tint included.
    #[inline]
    pub fn radiance(&self, d: Vec3A) -> Vec3A {
        Vec3A::splat(self.brightness(d)) * self.color
    }

    /// skybright.cal's `skybr` for direction `d`, grey.
    pub fn brightness(&self, d: Vec3A) -> f32 {
        let dz = d.y;
        let sky = match self.kind {
            SkyKind::Clear => {
                let cos_g = d.dot(self.sun).clamp(-1.0, 1.0);
                let gamma = cos_g.acos();
                let horizon = if dz > 0.01 { 1.0 - (-0.32 / dz).exp() } else { 1.0 };
                self.zenith * (0.91 + 10.0 * (-3.0 * gamma).exp() + 0.45 * cos_g * cos_g) * horizon * self.norm
            }
            SkyKind::Overcast => self.zenith * (1.0 + 2.0 * dz) / 3.0,
        };
        let a = (dz + 1.01).powi(10);
        let b = 1.0 / a;
        ((a * sky + b * self.ground) / (a + b)).max(0.0)
    }

    /// The inputs that define the sky, for the cache file's key.
    pub fn digest_words(&self) -> Vec<f32> {
        self.words.clone()
    }

    /// The sky's horizontal irradiance E_h = ∫ L D_y dω over the upper hemisphere
    /// by quadrature (a check on gensky's normalisation; tests use it).
    pub fn horizontal_irradiance(&self) -> f64 {
        let (nt, np) = (400, 800);
        let mut e = 0.0f64;
        for j in 0..nt {
            let ct = (j as f64 + 0.5) / nt as f64;
            let st = (1.0 - ct * ct).sqrt();
            for i in 0..np {
                let phi = 2.0 * std::f64::consts::PI * (i as f64 + 0.5) / np as f64;
                let d = Vec3A::new((st * phi.cos()) as f32, ct as f32, (st * phi.sin()) as f32);
                e += self.brightness(d) as f64 * ct;
            }
        }
        e * 2.0 * std::f64::consts::PI / (nt * np) as f64
    }
}

/// gensky's `normsc` for the clear sky: E₀ F₂ / L_z, a polynomial in
/// x = (alt − π/4)/(π/4).
fn clear_normalisation(alt: f64) -> f64 {
    const C: [f64; 5] = [2.766521, 0.547665, -0.369832, 0.009237, 0.059229];
    let x = (alt - std::f64::consts::FRAC_PI_4) / std::f64::consts::FRAC_PI_4;
    C.iter().rev().fold(0.0, |acc, c| acc * x + c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gensky_normalisation_matches_the_skys_horizontal_irradiance() {
        // gensky's ground glow without the sun is ρ_g E_h/π with E_h from its own
        // normalisation; the quadrature of the sky it describes must agree: exactly
        // 7/9 π L_z for overcast (the (1+2D_y)/3 law integrates to it; the horizon
        // blend changes it by < 0.2 %), and within the polynomial fit's error (a few
        // per cent, gensky's own) for clear skies at 20°–70°.
        let o = CieSky::new(SkyKind::Overcast, Vec3A::Y, 10.0, 1.0, 0.0, Vec3A::ONE);
        let e = o.horizontal_irradiance();
        assert!((e / (7.0 / 9.0 * std::f64::consts::PI * 10.0) - 1.0).abs() < 2e-3, "overcast E_h {e}");
        assert!((o.ground() as f64 - 10.0 * 0.777_778).abs() < 1e-3);
        for alt in [20f32, 45.0, 70.0] {
            let a = alt.to_radians();
            let sun = Vec3A::new(a.cos(), a.sin(), 0.0);
            let c = CieSky::new(SkyKind::Clear, sun, 10.0, 1.0, 0.0, Vec3A::ONE);
            let e = c.horizontal_irradiance();
            let from_gensky = std::f64::consts::PI * c.ground() as f64;
            assert!((e / from_gensky - 1.0).abs() < 0.05, "alt {alt}: quadrature {e}, gensky {from_gensky}");
        }
    }

    #[test]
    fn the_clear_sky_peaks_at_the_sun_and_its_zenith_is_the_given_radiance() {
        let a = 40f32.to_radians();
        let sun = Vec3A::new(0.0, a.sin(), -a.cos());
        let c = CieSky::new(SkyKind::Clear, sun, 7.0, 0.2, 0.0, Vec3A::ONE);
        // At the zenith γ = π/2 − alt, and F₂ is (0.274×) that same bracket, so
        // L(zenith) = L_z (1 − e^−0.32) / 0.274 = 0.9995 L_z: gensky's L_z is the
        // zenith to within its fit.
        let z = c.brightness(Vec3A::Y);
        assert!((z / 7.0 - (1.0 - (-0.32f32).exp()) / 0.274).abs() < 1e-4, "zenith {z}");
        assert!(c.brightness(sun) > 3.0 * z, "the circumsolar peak");
        // Far below the horizon only the ground glow remains.
        assert!((c.brightness(-Vec3A::Y) - c.ground()).abs() < 1e-3 * c.ground());
    }
}
