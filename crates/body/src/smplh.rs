//! SMPL ↔ SMPL-H conversions as BEHAVE's challenge evaluation does them (reference
//! `behave_format.md` §3.1, `body_models.md` §1.9).

/// SMPL's 72-D pose → SMPL-H's 156-D pose (`evaluate_base.smpl2smplh_pose`):
/// `p[..69] = smpl[..69]` (joints 0–22; SMPL's left_hand becomes SMPL-H's left_index1) and
/// `p[111..114] = smpl[69..72]` (SMPL's right_hand becomes right_index1), everything else 0.
/// Shorter input is zero-padded; extra values are ignored.
pub fn smpl_to_smplh_pose(smpl: &[f64]) -> Vec<f64> {
    let mut p = vec![0.0; 156];
    let mut s = smpl.to_vec();
    s.resize(72, 0.0);
    p[..69].copy_from_slice(&s[..69]);
    p[111..114].copy_from_slice(&s[69..72]);
    p
}

/// SMPL-H's 156-D pose → SMPL's 72-D pose, the inverse of [`smpl_to_smplh_pose`] on its image:
/// `smpl[..69] = p[..69]`, `smpl[69..72] = p[111..114]`; the other finger rotations are dropped.
pub fn smplh_to_smpl_pose(smplh: &[f64]) -> Vec<f64> {
    let mut p = smplh.to_vec();
    p.resize(156, 0.0);
    let mut s = vec![0.0; 72];
    s[..69].copy_from_slice(&p[..69]);
    s[69..72].copy_from_slice(&p[111..114]);
    s
}

/// The 24 "SMPL joints" of 52 SMPL-H joints: `jtrs[..23] ++ [jtrs[37]]` (joints 0–21, the
/// left_index1 standing in for SMPL's left_hand, then right_index1 for right_hand).
/// Returns `None` when fewer than 38 joints are given.
pub fn smplh_joints24(jtrs: &[[f64; 3]]) -> Option<Vec<[f64; 3]>> {
    if jtrs.len() < 38 {
        return None;
    }
    let mut out = jtrs[..23].to_vec();
    out.push(jtrs[37]);
    Some(out)
}
