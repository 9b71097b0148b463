//! Adult phenotypes and their rest shapes (reference `body_models.md` §2.5): MakeHuman's
//! macro-detail targets combined multilinearly. Only the adult anchors (age `young` = 2/3 and
//! `old` = 1) are used, so 192 targets suffice; race is fixed at 1/3 each, cup size and firmness
//! at 0.5 (which gives every breast target weight 0).

use super::error::Result;
use super::wheel::{Target, Wheel};
use rand::Rng;

/// The six exposed phenotype values, each in `[0, 1]` (age restricted to adults, `[2/3, 1]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phenotype {
    /// 0 = male, 1 = female.
    pub gender: f64,
    /// Anny age: 2/3 ≈ 16 years, 0.77 ≈ 18, 0.83 ≈ 64, 1 ≈ 110.
    pub age: f64,
    /// Muscle tone.
    pub muscle: f64,
    /// Body weight.
    pub weight: f64,
    /// Height (adult heights grow about 1.09 m from 0 to 1).
    pub height: f64,
    /// Proportions (0 = ideal, 1 = uncommon).
    pub proportions: f64,
}

/// Which sub-population a variant samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Population {
    /// Gender 0.
    Male,
    /// Gender 1.
    Female,
    /// Gender uniform in `[0, 1]` (both sexes and everything between).
    Mixed,
}

/// Age range sampled (≈ 17.5 to ≈ 78 years with Anny's calibration).
pub const AGE_RANGE: (f64, f64) = (0.75, 0.88);
/// Mean of the height parameter for gender 0 and gender 1 (≈ 1.77 m and ≈ 1.64 m at rest).
pub const HEIGHT_MEAN: (f64, f64) = (0.38, 0.40);
/// Standard deviation of the height parameter (≈ 7.6 cm).
pub const HEIGHT_STD: f64 = 0.07;
/// Mean and standard deviation of muscle and weight (clipped to `[0, 1]`).
pub const MUSCLE_WEIGHT: (f64, f64) = (0.5, 0.17);

/// A standard normal draw (Box–Muller).
pub(crate) fn normal(rng: &mut impl Rng) -> f64 {
    // Box–Muller; u1 in (0, 1].
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

impl Phenotype {
    /// Draws one adult of the population.
    pub fn sample(pop: Population, rng: &mut impl Rng) -> Self {
        let gender = match pop {
            Population::Male => 0.0,
            Population::Female => 1.0,
            Population::Mixed => rng.random::<f64>(),
        };
        let clip = |x: f64| x.clamp(0.0, 1.0);
        let age = AGE_RANGE.0 + (AGE_RANGE.1 - AGE_RANGE.0) * rng.random::<f64>();
        let muscle = clip(MUSCLE_WEIGHT.0 + MUSCLE_WEIGHT.1 * normal(rng));
        let weight = clip(MUSCLE_WEIGHT.0 + MUSCLE_WEIGHT.1 * normal(rng));
        let hm = HEIGHT_MEAN.0 + (HEIGHT_MEAN.1 - HEIGHT_MEAN.0) * gender;
        let height = clip(hm + HEIGHT_STD * normal(rng));
        let proportions = rng.random::<f64>();
        Phenotype { gender, age, muscle, weight, height, proportions }
    }
}

/// Phenotype features a blendshape's coefficient is a product over.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Feature {
    Gender,
    Age,
    Muscle,
    Weight,
    Height,
    Proportions,
    Race,
}

/// Piecewise-linear "hat" weights of `x` over evenly spaced anchors on `[0, 1]` (clamped).
fn hat(x: f64, n: usize) -> Vec<f64> {
    let t = x.clamp(0.0, 1.0) * (n - 1) as f64;
    (0..n).map(|i| (1.0 - (t - i as f64).abs()).max(0.0)).collect()
}

fn feature_weights(p: &Phenotype, f: Feature) -> Vec<f64> {
    match f {
        Feature::Gender => hat(p.gender, 2),
        // Adult anchors young (2/3) and old (1).
        Feature::Age => hat((p.age - 2.0 / 3.0) * 3.0, 2),
        Feature::Muscle => hat(p.muscle, 3),
        Feature::Weight => hat(p.weight, 3),
        Feature::Height => hat(p.height, 2),
        Feature::Proportions => hat(p.proportions, 2),
        Feature::Race => vec![1.0 / 3.0; 3],
    }
}

const GENDERS: [&str; 2] = ["male", "female"];
const AGES: [&str; 2] = ["young", "old"];
const MUSCLES: [&str; 3] = ["minmuscle", "averagemuscle", "maxmuscle"];
const WEIGHTS: [&str; 3] = ["minweight", "averageweight", "maxweight"];
const HEIGHTS: [&str; 2] = ["minheight", "maxheight"];
const PROPS: [&str; 2] = ["idealproportions", "uncommonproportions"];
const RACES: [&str; 3] = ["african", "asian", "caucasian"];

/// One macro-detail blendshape: the target and the (feature, variation) factors of its weight.
struct Blendshape {
    factors: Vec<(Feature, usize)>,
    target: Target,
}

/// The base-mesh template plus the adult macro-detail blendshapes (decimetres, OBJ axes).
pub struct AdultShapes {
    template: Vec<[f64; 3]>,
    shapes: Vec<Blendshape>,
}

impl AdultShapes {
    /// Loads the 192 adult targets from the wheel.
    pub fn load(wheel: &mut Wheel, template: Vec<[f64; 3]>) -> Result<Self> {
        use Feature::*;
        let n = template.len();
        let mut shapes = Vec::new();
        let md = "macrodetails";
        for (gi, g) in GENDERS.iter().enumerate() {
            for (ai, a) in AGES.iter().enumerate() {
                for (ri, r) in RACES.iter().enumerate() {
                    shapes.push(Blendshape {
                        factors: vec![(Race, ri), (Gender, gi), (Age, ai)],
                        target: wheel.read_target(&format!("{md}/{r}-{g}-{a}.target.gz"), n)?,
                    });
                }
                for (mi, m) in MUSCLES.iter().enumerate() {
                    for (wi, w) in WEIGHTS.iter().enumerate() {
                        let base = vec![(Gender, gi), (Age, ai), (Muscle, mi), (Weight, wi)];
                        let name = format!("{md}/universal-{g}-{a}-{m}-{w}.target.gz");
                        shapes.push(Blendshape {
                            factors: base.clone(),
                            target: wheel.read_target(&name, n)?,
                        });
                        for (hi, h) in HEIGHTS.iter().enumerate() {
                            let mut f = base.clone();
                            f.push((Height, hi));
                            let name = format!("{md}/height/{g}-{a}-{m}-{w}-{h}.target.gz");
                            shapes.push(Blendshape {
                                factors: f,
                                target: wheel.read_target(&name, n)?,
                            });
                        }
                        for (pi, p) in PROPS.iter().enumerate() {
                            let mut f = base.clone();
                            f.push((Proportions, pi));
                            let name = format!("{md}/proportions/{g}-{a}-{m}-{w}-{p}.target.gz");
                            shapes.push(Blendshape {
                                factors: f,
                                target: wheel.read_target(&name, n)?,
                            });
                        }
                    }
                }
            }
        }
        Ok(Self { template, shapes })
    }

    /// Number of loaded blendshapes.
    pub fn num_targets(&self) -> usize {
        self.shapes.len()
    }

    /// Rest positions of all base-mesh vertices for a phenotype, in **metres** (0.1 · OBJ).
    pub fn rest_positions(&self, p: &Phenotype) -> Vec<[f64; 3]> {
        use Feature::*;
        let fw: Vec<(Feature, Vec<f64>)> = [Gender, Age, Muscle, Weight, Height, Proportions, Race]
            .into_iter()
            .map(|f| (f, feature_weights(p, f)))
            .collect();
        let weight_of =
            |f: Feature, i: usize| fw.iter().find(|(g, _)| *g == f).map_or(0.0, |(_, w)| w[i]);
        let mut v = self.template.clone();
        for bs in &self.shapes {
            let c: f64 = bs.factors.iter().map(|&(f, i)| weight_of(f, i)).product();
            if c == 0.0 {
                continue;
            }
            for &(i, d) in &bs.target {
                let p = &mut v[i as usize];
                for k in 0..3 {
                    p[k] += c * d[k];
                }
            }
        }
        for p in &mut v {
            *p = p.map(|x| 0.1 * x);
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn hat_weights_partition_unity() {
        assert_eq!(hat(0.0, 3), vec![1.0, 0.0, 0.0]);
        assert_eq!(hat(0.75, 3), vec![0.0, 0.5, 0.5]);
        assert_eq!(hat(2.0, 2), vec![0.0, 1.0]);
        let p = Phenotype {
            gender: 0.25,
            age: 0.75,
            muscle: 0.5,
            weight: 0.1,
            height: 0.4,
            proportions: 0.9,
        };
        for f in [Feature::Gender, Feature::Age, Feature::Weight, Feature::Race] {
            let s: f64 = feature_weights(&p, f).iter().sum();
            assert!((s - 1.0).abs() < 1e-12);
        }
        assert!((feature_weights(&p, Feature::Age)[1] - 0.25).abs() < 1e-12);
    }

    #[test]
    fn sampling_is_seeded_and_in_range() {
        let mut a = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut b = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..200 {
            let p = Phenotype::sample(Population::Mixed, &mut a);
            assert_eq!(p, Phenotype::sample(Population::Mixed, &mut b));
            for x in [p.gender, p.muscle, p.weight, p.height, p.proportions] {
                assert!((0.0..=1.0).contains(&x));
            }
            assert!(p.age >= AGE_RANGE.0 && p.age <= AGE_RANGE.1);
        }
    }
}
