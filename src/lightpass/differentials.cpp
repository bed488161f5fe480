#include "lightpass/differentials.h"

namespace penumbra {

RayDifferentials transfer(const RayDifferentials& r, Vec3 d, double t, Vec3 n) {
    RayDifferentials out = r;
    double dn = dot(d, n);
    if (std::abs(dn) < 1e-12) dn = std::copysign(1e-12, dn == 0 ? 1.0 : dn);
    for (int k = 0; k < 2; ++k) {
        Vec3 p = r.dp[size_t(k)] + r.dd[size_t(k)] * t;
        out.dp[size_t(k)] = p - d * (dot(p, n) / dn);
    }
    return out;
}

Vec3 normal_derivative(const Surface& s, Vec3 dp, double sign) {
    switch (s.kind) {
        case SurfaceKind::Sphere:
            return dp * (sign / s.radius);
        case SurfaceKind::CylinderBand:
            return (dp - s.frame.n * dot(dp, s.frame.n)) * (sign / s.radius);
        default:
            return Vec3(0.0);
    }
}

RayDifferentials reflect_differentials(const RayDifferentials& r, Vec3 d, Vec3 n, const Surface& s,
                                       double sign) {
    RayDifferentials out = r;
    double ci = -dot(d, n);
    for (size_t k = 0; k < 2; ++k) {
        Vec3 dn = normal_derivative(s, r.dp[k], sign);
        double dci = -(dot(r.dd[k], n) + dot(d, dn));
        out.dd[k] = r.dd[k] + (n * dci + dn * ci) * 2;
    }
    return out;
}

RayDifferentials refract_differentials(const RayDifferentials& r, Vec3 d, Vec3 n, double eta,
                                       Vec3 t_dir, const Surface& s, double sign) {
    RayDifferentials out = r;
    double ci = -dot(d, n);
    double ct = -dot(t_dir, n);
    double mu = ct - eta * ci;  // t_dir = eta d - mu n
    for (size_t k = 0; k < 2; ++k) {
        Vec3 dn = normal_derivative(s, r.dp[k], sign);
        double dci = -(dot(r.dd[k], n) + dot(d, dn));
        double dmu = (eta * eta * ci / ct - eta) * dci;
        out.dd[k] = r.dd[k] * eta - n * dmu - dn * mu;
    }
    return out;
}

}  // namespace penumbra
