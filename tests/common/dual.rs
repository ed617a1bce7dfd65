//! Small dual-number vector algebra for the independent derivations of the models
//! (`tests/model.rs`, `tests/team.rs`): 3-vectors and 3×3 matrices as arrays over any
//! `DualNum`, the elementary rotations and their derivatives.
#![allow(dead_code)]

use num_dual::DualNum;

pub type M3<S> = [[S; 3]; 3];
pub type V3<S> = [S; 3];

pub fn c<S: DualNum<Primitive = f64> + Copy>(x: f64) -> S {
    S::from(x)
}
pub fn mm<S: DualNum<Primitive = f64> + Copy>(a: &M3<S>, b: &M3<S>) -> M3<S> {
    let mut r = [[c::<S>(0.0); 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            for k in 0..3 {
                r[i][j] += a[i][k] * b[k][j];
            }
        }
    }
    r
}
pub fn mv<S: DualNum<Primitive = f64> + Copy>(a: &M3<S>, v: &V3<S>) -> V3<S> {
    let mut r = [c::<S>(0.0); 3];
    for i in 0..3 {
        for k in 0..3 {
            r[i] += a[i][k] * v[k];
        }
    }
    r
}
pub fn tr<S: DualNum<Primitive = f64> + Copy>(a: &M3<S>) -> M3<S> {
    let mut r = *a;
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = a[j][i];
        }
    }
    r
}
pub fn cross<S: DualNum<Primitive = f64> + Copy>(a: &V3<S>, b: &V3<S>) -> V3<S> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
pub fn add<S: DualNum<Primitive = f64> + Copy>(a: &V3<S>, b: &V3<S>) -> V3<S> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
pub fn scale<S: DualNum<Primitive = f64> + Copy>(a: &V3<S>, k: S) -> V3<S> {
    [a[0] * k, a[1] * k, a[2] * k]
}
pub fn rx<S: DualNum<Primitive = f64> + Copy>(a: S) -> M3<S> {
    let (s, co) = (a.sin(), a.cos());
    let (o, z) = (c(1.0), c(0.0));
    [[o, z, z], [z, co, -s], [z, s, co]]
}
pub fn ry<S: DualNum<Primitive = f64> + Copy>(a: S) -> M3<S> {
    let (s, co) = (a.sin(), a.cos());
    let (o, z) = (c(1.0), c(0.0));
    [[co, z, s], [z, o, z], [-s, z, co]]
}
pub fn rz<S: DualNum<Primitive = f64> + Copy>(a: S) -> M3<S> {
    let (s, co) = (a.sin(), a.cos());
    let (o, z) = (c(1.0), c(0.0));
    [[co, -s, z], [s, co, z], [z, z, o]]
}
/// d/da Rx(a), d/da Ry(a).
pub fn drx<S: DualNum<Primitive = f64> + Copy>(a: S) -> M3<S> {
    let (s, co) = (a.sin(), a.cos());
    let z = c(0.0);
    [[z, z, z], [z, -s, -co], [z, co, -s]]
}
pub fn dry<S: DualNum<Primitive = f64> + Copy>(a: S) -> M3<S> {
    let (s, co) = (a.sin(), a.cos());
    let z = c(0.0);
    [[-s, z, co], [z, z, z], [-co, z, -s]]
}
