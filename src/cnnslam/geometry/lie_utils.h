#pragma once
// Shared scalar helpers for the Lie groups: the small-angle threshold per scalar type and the
// trigonometric coefficients of the SO(3)/SE(3) closed forms, each with a Taylor branch so that
// no 0/0 (or catastrophic cancellation) happens near theta = 0.
#include <cmath>
#include <type_traits>

#include <Eigen/Core>

namespace cnnslam::geometry {

// Below this angle (radians) exp/log switch to short Taylor series (their closed forms have no
// cancellation, only the 0/0 at exactly zero to avoid).
template <typename T>
constexpr T smallAngle() {
  if constexpr (std::is_same_v<T, float>) {
    return T(1e-3);
  } else {
    return T(1e-5);
  }
}

// Below this angle the Jacobian coefficients, whose closed forms cancel catastrophically
// ((t - sin t)/t^3 and worse), use their Taylor series to order t^6; the truncation error there
// is ~t^8 / 9! (3e-22 double, 3e-14 float).
template <typename T>
constexpr T seriesAngle() {
  if constexpr (std::is_same_v<T, float>) {
    return T(1e-1);
  } else {
    return T(1e-2);
  }
}

// Machine epsilon used to stop the series of the Sim(3) Jacobians.
template <typename T>
constexpr T seriesEpsilon() {
  return Eigen::NumTraits<T>::epsilon();
}

namespace detail {

// Coefficients of exp and the left Jacobian of SO(3) for an angle theta (given theta^2 too):
//   a = sin(t)/t, b = (1 - cos t)/t^2, c = (t - sin t)/t^3.
template <typename T>
struct So3Coeffs {
  T a, b, c;
};

template <typename T>
So3Coeffs<T> so3Coeffs(T theta, T theta_sq) {
  So3Coeffs<T> k;
  if (theta < seriesAngle<T>()) {
    const T x = theta_sq;
    k.a = T(1) - x * (T(1) / T(6) - x * (T(1) / T(120) - x / T(5040)));
    k.b = T(0.5) - x * (T(1) / T(24) - x * (T(1) / T(720) - x / T(40320)));
    k.c = T(1) / T(6) - x * (T(1) / T(120) - x * (T(1) / T(5040) - x / T(362880)));
  } else {
    const T s = std::sin(theta);
    const T sh = std::sin(T(0.5) * theta);
    k.a = s / theta;
    k.b = T(2) * sh * sh / theta_sq;  // 1 - cos t = 2 sin^2(t/2), exact for small t
    k.c = (theta - s) / (theta_sq * theta);
  }
  return k;
}

// Coefficient of W^2 in the inverse left Jacobian of SO(3): 1/t^2 - cot(t/2) / (2t).
// Finite at t = pi (cot(pi/2) = 0); singular only at t = 2 pi k.
template <typename T>
T so3InvJacobianCoeff(T theta, T theta_sq) {
  if (theta < seriesAngle<T>()) {
    const T x = theta_sq;
    return T(1) / T(12) + x * (T(1) / T(720) + x * (T(1) / T(30240) + x / T(1209600)));
  }
  const T half = T(0.5) * theta;
  return T(1) / theta_sq - std::cos(half) / (std::sin(half) * T(2) * theta);
}

// Higher coefficients of the SE(3) Jacobian block Q (Barfoot & Furgale 2014):
//   e = (t^2 + 2 cos t - 2) / (2 t^4),  f = (2t - 3 sin t + t cos t) / (2 t^5).
template <typename T>
struct Se3QCoeffs {
  T c, e, f;
};

template <typename T>
Se3QCoeffs<T> se3QCoeffs(T theta, T theta_sq) {
  Se3QCoeffs<T> k;
  if (theta < seriesAngle<T>()) {
    const T x = theta_sq;
    k.c = T(1) / T(6) - x * (T(1) / T(120) - x * (T(1) / T(5040) - x / T(362880)));
    k.e = T(1) / T(24) - x * (T(1) / T(720) - x * (T(1) / T(40320) - x / T(3628800)));
    k.f = T(1) / T(120) - x * (T(1) / T(2520) - x * (T(1) / T(120960) - x / T(9979200)));
  } else {
    const T s = std::sin(theta);
    const T co = std::cos(theta);
    const T t4 = theta_sq * theta_sq;
    k.c = (theta - s) / (theta_sq * theta);
    const T sh = std::sin(T(0.5) * theta);
    k.e = (theta_sq - T(4) * sh * sh) / (T(2) * t4);  // 2 cos t - 2 = -4 sin^2(t/2)
    k.f = (T(2) * theta - T(3) * s + theta * co) / (T(2) * t4 * theta);
  }
  return k;
}

}  // namespace detail
}  // namespace cnnslam::geometry
