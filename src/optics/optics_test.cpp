#include <gtest/gtest.h>

#include "core/rng.h"
#include "optics/bsdf.h"
#include "optics/luminaire.h"

namespace penumbra {
namespace {

TEST(Bsdf, CosinePdfIntegratesToOneAndMatchesSampling) {
    // Midpoint quadrature of cos/pi over the hemisphere.
    const int n = 400;
    double integral = 0;
    for (int i = 0; i < n; ++i) {
        double theta = (i + 0.5) * (kPi / 2) / n;
        integral += std::cos(theta) / kPi * std::sin(theta) * (kPi / 2 / n) * 2 * kPi;
    }
    EXPECT_NEAR(integral, 1.0, 1e-5);
    // Histogram of sampled cos(theta) against the pdf's prediction: P(cos < c) = c^2.
    Vec3 normal = normalize(Vec3(0.3, -0.5, 0.8));
    Rng rng(3);
    const int bins = 10, samples = 200000;
    int count[bins] = {};
    for (int i = 0; i < samples; ++i) {
        Vec3 d = sample_cosine_hemisphere(normal, rng.uniform2());
        EXPECT_NEAR(length(d), 1, 1e-12);
        double c = dot(d, normal);
        ASSERT_GE(c, 0);
        count[std::min(bins - 1, int(c * bins))]++;
    }
    for (int b = 0; b < bins; ++b) {
        double lo = double(b) / bins, hi = double(b + 1) / bins;
        double expected = (hi * hi - lo * lo) * samples;
        EXPECT_NEAR(count[b], expected, 5 * std::sqrt(expected)) << "bin " << b;
    }
}

TEST(Bsdf, UniformSphereIsUniform) {
    Rng rng(5);
    int upper = 0, n = 100000;
    Vec3 mean(0.0);
    for (int i = 0; i < n; ++i) {
        Vec3 d = sample_uniform_sphere(rng.uniform2());
        mean += d / n;
        upper += d.z > 0.5;  // cap of solid angle pi: a quarter of the sphere
    }
    EXPECT_NEAR(length(mean), 0, 0.01);
    EXPECT_NEAR(upper / double(n), 0.25, 0.005);
}

TEST(Bsdf, FresnelNormalIncidenceReciprocityAndTotalInternalReflection) {
    double n = 1.5;
    EXPECT_NEAR(fresnel_dielectric(1.0, 1 / n), std::pow((n - 1) / (n + 1), 2), 1e-12);
    // Reciprocity: the same interface crossed either way reflects the same fraction.
    for (double ci : {0.9, 0.6, 0.3, 0.1}) {
        double si = std::sqrt(1 - ci * ci);
        double st = si / n, ct = std::sqrt(1 - st * st);
        EXPECT_NEAR(fresnel_dielectric(ci, 1 / n), fresnel_dielectric(ct, n), 1e-12);
    }
    // Beyond the critical angle from inside glass.
    double critical = std::asin(1 / n);
    EXPECT_EQ(fresnel_dielectric(std::cos(critical + 0.01), n), 1.0);
    EXPECT_LT(fresnel_dielectric(std::cos(critical - 0.01), n), 1.0);
    // Brewster's angle: p-polarised reflection vanishes, so F = rs^2 / 2.
    double brewster = std::atan(n);
    double ci = std::cos(brewster), ct = std::cos(kPi / 2 - brewster);
    double rs = (ci - n * ct) / (ci + n * ct);
    EXPECT_NEAR(fresnel_dielectric(ci, 1 / n), 0.5 * rs * rs, 1e-12);
}

TEST(Bsdf, RefractionObeysSnellAndSplitConservesEnergy) {
    Material glass;
    glass.type = MaterialType::Dielectric;
    glass.ior = 1.5;
    Vec3 ng(0, 0, 1);
    Vec3 d = normalize(Vec3(0.6, 0, -0.8));
    DielectricSplit s = split_dielectric(glass, d, ng);
    ASSERT_TRUE(s.transmitted);
    double sin_i = 0.6, sin_t = std::hypot(s.transmitted->direction.x, s.transmitted->direction.y);
    EXPECT_NEAR(sin_i, 1.5 * sin_t, 1e-12);
    EXPECT_LT(s.transmitted->direction.z, 0);
    EXPECT_NEAR(s.reflected.weight.x + s.transmitted->weight.x, 1.0, 1e-12);
    // From inside at a steep angle: total internal reflection, all reflected.
    DielectricSplit tir = split_dielectric(glass, normalize(Vec3(0.9, 0, 0.3)), ng);
    EXPECT_FALSE(tir.transmitted);
    EXPECT_EQ(tir.reflected.weight.x, 1.0);
    EXPECT_LT(tir.reflected.direction.z, 0);
}

// Irradiance from a sphere by brute-force quadrature over its visible surface.
double quadrature_factor(Vec3 x, Vec3 n, Vec3 c, double r) {
    const int nt = 600, np = 600;
    double f = 0;
    for (int i = 0; i < nt; ++i)
        for (int j = 0; j < np; ++j) {
            double z = -1 + 2 * (i + 0.5) / nt, phi = 2 * kPi * (j + 0.5) / np;
            double s = std::sqrt(1 - z * z);
            Vec3 m(s * std::cos(phi), s * std::sin(phi), z);
            Vec3 y = c + m * r;
            Vec3 w = y - x;
            double d2 = length_squared(w);
            w = w / std::sqrt(d2);
            double cos_src = -dot(w, m), cos_rec = dot(w, n);
            if (cos_src <= 0 || cos_rec <= 0) continue;
            double dA = r * r * (2.0 / nt) * (2 * kPi / np);
            f += cos_src * cos_rec / (kPi * d2) * dA;
        }
    return f;
}

TEST(Luminaire, ConfigurationFactorMatchesQuadratureIncludingTheHorizon) {
    Vec3 c(0, 0, 0);
    double r = 1;
    for (double H : {1.2, 2.0, 5.0})
        for (double theta_deg : {0.0, 40.0, 70.0, 85.0, 90.0, 100.0, 110.0}) {
            double th = theta_deg * kPi / 180;
            Vec3 x(-H, 0, 0);                       // centre is along +x from x
            Vec3 n(std::cos(th), std::sin(th), 0);  // angle theta to the centre
            double exact = sphere_configuration_factor(x, n, c, r);
            double quad = quadrature_factor(x, n, c, r);
            EXPECT_NEAR(exact, quad, 2e-3 * std::max(quad, 0.05))
                << "H " << H << " theta " << theta_deg;
        }
    // Wholly above: the point-source value; wholly below: zero.
    EXPECT_NEAR(sphere_configuration_factor({0, -3, 0}, {0, 1, 0}, c, r), 1.0 / 9, 1e-15);
    EXPECT_EQ(sphere_configuration_factor({0, 3, 0}, {0, 1, 0}, c, r), 0.0);
}

TEST(Luminaire, UnoccludedIrradianceIsPointSourceWhenAbove) {
    SphereLuminaire l{{0, 2, 0}, 0.1, Rgb(100.0)};
    Vec3 x(1, 0, 0);
    double d2 = 5, cos = 2 / std::sqrt(5.0);
    EXPECT_NEAR(unoccluded_irradiance(l, x, {0, 1, 0}).x, 100 * cos / (4 * kPi * d2), 1e-12);
}

TEST(Luminaire, ConeSamplesHitTheSphereUniformly) {
    SphereLuminaire l{{0.5, 3, -1}, 0.7, Rgb(1.0)};
    Vec3 x(0, 0, 0);
    auto cone = sphere_cone(l, x);
    ASSERT_TRUE(cone);
    Rng rng(9);
    double mean_cos = 0;
    const int n = 50000;
    for (int i = 0; i < n; ++i) {
        ConeSample s = sample_sphere_cone(l, *cone, rng.uniform2());
        Vec3 y = x + s.direction * s.distance;
        ASSERT_NEAR(length(y - l.center), l.radius, 1e-9);
        mean_cos += dot(s.direction, cone->axis) / n;
    }
    // Uniform in solid angle: E[cos] = (1 + cos_max) / 2.
    EXPECT_NEAR(mean_cos, (1 + cone->cos_max) / 2, 2e-4);
}

}  // namespace
}  // namespace penumbra
