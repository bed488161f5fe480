#include "optics/bsdf.h"

namespace penumbra {

std::optional<Vec3> refract(Vec3 d, Vec3 n, double eta) {
    double cos_i = -dot(d, n);
    double sin2_t = eta * eta * std::max(0.0, 1 - cos_i * cos_i);
    if (sin2_t >= 1) return std::nullopt;
    double cos_t = std::sqrt(1 - sin2_t);
    return normalize(d * eta + n * (eta * cos_i - cos_t));
}

double fresnel_dielectric(double cos_i, double eta) {
    cos_i = std::clamp(cos_i, 0.0, 1.0);
    double sin2_t = eta * eta * (1 - cos_i * cos_i);
    if (sin2_t >= 1) return 1.0;
    double cos_t = std::sqrt(1 - sin2_t);
    // eta = n1 / n2: r_s = (n1 cos_i - n2 cos_t) / (n1 cos_i + n2 cos_t), divided through by n2.
    double rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    double rp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    return 0.5 * (rs * rs + rp * rp);
}

Vec3 sample_cosine_hemisphere(Vec3 n, Vec2 u) {
    double r = std::sqrt(u.x);
    double phi = 2 * kPi * u.y;
    double z = std::sqrt(std::max(0.0, 1 - u.x));
    return Frame(n).to_world({r * std::cos(phi), r * std::sin(phi), z});
}

Vec3 sample_uniform_sphere(Vec2 u) {
    double z = 1 - 2 * u.x;
    double r = std::sqrt(std::max(0.0, 1 - z * z));
    double phi = 2 * kPi * u.y;
    return {r * std::cos(phi), r * std::sin(phi), z};
}

DielectricSplit split_dielectric(const Material& m, Vec3 d, Vec3 ng) {
    bool entering = dot(d, ng) < 0;
    Vec3 n = entering ? ng : -ng;
    double eta = entering ? 1.0 / m.ior : m.ior;
    double cos_i = -dot(d, n);
    double f = fresnel_dielectric(cos_i, eta);
    DielectricSplit out;
    out.reflected = {reflect(d, n), Rgb(f), false};
    if (f < 1) {
        if (auto t = refract(d, n, eta))
            out.transmitted = SpecularBranch{*t, m.tint * (1 - f), true};
        else
            out.reflected.weight = Rgb(1.0);
    }
    return out;
}

SpecularBranch sample_specular(const Material& m, Vec3 d, Vec3 ng, double u) {
    if (m.type == MaterialType::Mirror) {
        Vec3 n = dot(ng, d) < 0 ? ng : -ng;
        return {reflect(d, n), m.reflectance, false};
    }
    DielectricSplit split = split_dielectric(m, d, ng);
    double pr = split.transmitted ? split.reflected.weight.x : 1.0;
    if (u < pr) return {split.reflected.direction, split.reflected.weight / pr, false};
    return {split.transmitted->direction, split.transmitted->weight / (1 - pr), true};
}

}  // namespace penumbra
