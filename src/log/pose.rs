//! The aircraft's pose on the log's `/tf` channel (a `foxglove.FrameTransform`,
//! log schema 1.2): the frame conventions and the conversion from the
//! flight-dynamics ones.
//!
//! The plant works in aerospace axes: earth axes north–east–down (NED) and
//! body axes forward–right–down (FRD), attitude as the Euler angles
//! ψ (yaw), θ (pitch), φ (roll) in the z-y'-x'' order of flight mechanics.
//! Foxglove's 3D panel uses the ROS convention, z up. The log therefore
//! writes:
//!
//! - the parent frame [`FRAME_WORLD`] (`world`): x north, y west, z up
//!   (NED turned 180° about north);
//! - the child frame [`FRAME_BODY`] (`base_link`): x forward, y left, z up
//!   (FRD turned 180° about the forward axis);
//! - translation `(north, −east, −down)` in metres, rotation the body
//!   attitude in those axes as a unit quaternion `(x, y, z, w)`.
//!
//! Turning both frames by the same 180° about x conjugates the NED
//! attitude quaternion `(w, x, y, z)` into `(w, x, −y, −z)`.

/// The parent frame of `/tf`: x north, y west, z up.
pub const FRAME_WORLD: &str = "world";
/// The aircraft's frame on `/tf`: x forward, y left, z up.
pub const FRAME_BODY: &str = "base_link";

/// A pose of [`FRAME_BODY`] in [`FRAME_WORLD`] (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// `(x, y, z)` in metres, z up.
    pub translation_m: [f64; 3],
    /// Unit quaternion `(x, y, z, w)`.
    pub rotation_xyzw: [f64; 4],
}

impl Pose {
    /// The pose of an aircraft at `position_ned_m` (north, east, down) with
    /// Euler angles `phi_rad`, `theta_rad`, `psi_rad` (z-y'-x'').
    pub fn from_ned(position_ned_m: [f64; 3], phi_rad: f64, theta_rad: f64, psi_rad: f64) -> Self {
        let [w, x, y, z] = ned_quaternion(phi_rad, theta_rad, psi_rad);
        let [n, e, d] = position_ned_m;
        Pose {
            translation_m: [n, -e, -d],
            rotation_xyzw: [x, -y, -z, w],
        }
    }
}

/// The quaternion `(w, x, y, z)` of body-to-NED for the z-y'-x'' Euler
/// angles (the flight-mechanics formula, e.g. Stevens & Lewis, *Aircraft
/// Control and Simulation*, chapter 1); checked against [`body_to_ned`]
/// by the tests.
fn ned_quaternion(phi: f64, theta: f64, psi: f64) -> [f64; 4] {
    let (sf, cf) = (phi / 2.0).sin_cos();
    let (st, ct) = (theta / 2.0).sin_cos();
    let (sp, cp) = (psi / 2.0).sin_cos();
    [
        cf * ct * cp + sf * st * sp,
        sf * ct * cp - cf * st * sp,
        cf * st * cp + sf * ct * sp,
        cf * ct * sp - sf * st * cp,
    ]
}

/// Body-to-NED rotation of a body vector for the z-y'-x'' Euler angles:
/// what the recorder integrates the position with when the plant gives
/// body velocities only.
pub fn body_to_ned(v_body: [f64; 3], phi: f64, theta: f64, psi: f64) -> [f64; 3] {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = psi.sin_cos();
    let [u, v, w] = v_body;
    [
        ct * cp * u + (sf * st * cp - cf * sp) * v + (cf * st * cp + sf * sp) * w,
        ct * sp * u + (sf * st * sp + cf * cp) * v + (cf * st * sp - sf * cp) * w,
        -st * u + sf * ct * v + cf * ct * w,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    /// Rounding of a few sin/cos products.
    const TOL: f64 = 1e-12;

    /// Rotates `v` by the unit quaternion `(x, y, z, w)`.
    fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
        let [x, y, z, w] = q;
        let u = [x, y, z];
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let t = cross(u, v).map(|c| 2.0 * c);
        let ut = cross(u, t);
        [0, 1, 2].map(|i| v[i] + w * t[i] + ut[i])
    }

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() < TOL)
    }

    #[test]
    fn the_quaternion_agrees_with_the_rotation_matrix_in_z_up_axes() {
        // Identity: the flip of both frames turns FRD (1,2,3) into FLU
        // (1,-2,-3), and the quaternion must rotate that like the matrix
        // rotates the FRD vector, flipped the same way.
        for (phi, theta, psi) in [(0.3, -0.2, 1.1), (-1.0, 0.7, -2.5), (0.0, FRAC_PI_2, 0.4)] {
            let pose = Pose::from_ned([0.0; 3], phi, theta, psi);
            let q = pose.rotation_xyzw;
            let norm: f64 = q.iter().map(|c| c * c).sum();
            assert!((norm - 1.0).abs() < TOL, "{q:?}");
            let v = [1.0, 2.0, 3.0];
            let [n, e, d] = body_to_ned(v, phi, theta, psi);
            assert!(close(rotate(q, [1.0, -2.0, -3.0]), [n, -e, -d]));
        }
    }

    #[test]
    fn nose_up_pitch_points_the_forward_axis_up() {
        let q = Pose::from_ned([0.0; 3], 0.0, 0.5, 0.0).rotation_xyzw;
        let nose = rotate(q, [1.0, 0.0, 0.0]);
        assert!(close(nose, [0.5f64.cos(), 0.0, 0.5f64.sin()]), "{nose:?}");
        // Yaw right (towards east) turns the nose towards -y (west is +y).
        let q = Pose::from_ned([0.0; 3], 0.0, 0.0, 0.5).rotation_xyzw;
        let nose = rotate(q, [1.0, 0.0, 0.0]);
        assert!(
            close(nose, [0.5f64.cos(), -(0.5f64.sin()), 0.0]),
            "{nose:?}"
        );
    }

    #[test]
    fn translation_is_north_west_up() {
        let p = Pose::from_ned([1.0, 2.0, 3.0], 0.0, 0.0, 0.0);
        assert_eq!(p.translation_m, [1.0, -2.0, -3.0]);
    }
}
