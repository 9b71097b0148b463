//! A small baseline JPEG encoder for the simulator's colour images and JPEG masks: standard
//! JFIF files (SOF0 baseline DCT, the Annex K quantisation tables scaled by IJG quality, the
//! Annex K Huffman tables), written byte-deterministically.
//!
//! Why not `image`'s encoder: at 640×480 it costs ~15 ms per colour image (generic per-pixel
//! access, 4:4:4, a libm `round` per coefficient), a quarter of the simulator's per-frame budget.
//! This one does what libjpeg / OpenCV's `imwrite` do by default — YCbCr 4:2:0 for colour (the
//! Kinect captures BEHAVE ships were written that way), the AAN floating-point DCT (libjpeg's
//! `jfdctflt`) — plus one shortcut that changes nothing in the output: a block whose 64 samples
//! are equal has only a DC coefficient, so its DCT is skipped (binary masks are almost all such
//! blocks). The float arithmetic is IEEE without fused operations, so the bytes are the same on
//! every run and machine.

/// IJG default quality used for the colour images and masks (as `behave_data::imageio`).
pub const QUALITY: u8 = behave_data::imageio::JPEG_QUALITY;

#[rustfmt::skip]
const LUMA_Q: [u8; 64] = [
    16, 11, 10, 16, 24, 40, 51, 61, 12, 12, 14, 19, 26, 58, 60, 55,
    14, 13, 16, 24, 40, 57, 69, 56, 14, 17, 22, 29, 51, 87, 80, 62,
    18, 22, 37, 56, 68, 109, 103, 77, 24, 35, 55, 64, 81, 104, 113, 92,
    49, 64, 78, 87, 103, 121, 120, 101, 72, 92, 95, 98, 112, 100, 103, 99,
];
#[rustfmt::skip]
const CHROMA_Q: [u8; 64] = [
    17, 18, 24, 47, 99, 99, 99, 99, 18, 21, 26, 66, 99, 99, 99, 99,
    24, 26, 56, 99, 99, 99, 99, 99, 47, 66, 99, 99, 99, 99, 99, 99,
    99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99,
    99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99,
];
/// Natural (row-major) index of the k-th coefficient in zigzag order.
#[rustfmt::skip]
const ZIGZAG: [usize; 64] = [
    0, 1, 8, 16, 9, 2, 3, 10, 17, 24, 32, 25, 18, 11, 4, 5,
    12, 19, 26, 33, 40, 48, 41, 34, 27, 20, 13, 6, 7, 14, 21, 28,
    35, 42, 49, 56, 57, 50, 43, 36, 29, 22, 15, 23, 30, 37, 44, 51,
    58, 59, 52, 45, 38, 31, 39, 46, 53, 60, 61, 54, 47, 55, 62, 63,
];
const DC_LUMA_BITS: [u8; 16] = [0, 1, 5, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0];
const DC_CHROMA_BITS: [u8; 16] = [0, 3, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0];
const DC_VALUES: [u8; 12] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11];
const AC_LUMA_BITS: [u8; 16] = [0, 2, 1, 3, 3, 2, 4, 3, 5, 5, 4, 4, 0, 0, 1, 0x7D];
#[rustfmt::skip]
const AC_LUMA_VALUES: [u8; 162] = [
    0x01, 0x02, 0x03, 0x00, 0x04, 0x11, 0x05, 0x12, 0x21, 0x31, 0x41, 0x06, 0x13, 0x51, 0x61, 0x07,
    0x22, 0x71, 0x14, 0x32, 0x81, 0x91, 0xA1, 0x08, 0x23, 0x42, 0xB1, 0xC1, 0x15, 0x52, 0xD1, 0xF0,
    0x24, 0x33, 0x62, 0x72, 0x82, 0x09, 0x0A, 0x16, 0x17, 0x18, 0x19, 0x1A, 0x25, 0x26, 0x27, 0x28,
    0x29, 0x2A, 0x34, 0x35, 0x36, 0x37, 0x38, 0x39, 0x3A, 0x43, 0x44, 0x45, 0x46, 0x47, 0x48, 0x49,
    0x4A, 0x53, 0x54, 0x55, 0x56, 0x57, 0x58, 0x59, 0x5A, 0x63, 0x64, 0x65, 0x66, 0x67, 0x68, 0x69,
    0x6A, 0x73, 0x74, 0x75, 0x76, 0x77, 0x78, 0x79, 0x7A, 0x83, 0x84, 0x85, 0x86, 0x87, 0x88, 0x89,
    0x8A, 0x92, 0x93, 0x94, 0x95, 0x96, 0x97, 0x98, 0x99, 0x9A, 0xA2, 0xA3, 0xA4, 0xA5, 0xA6, 0xA7,
    0xA8, 0xA9, 0xAA, 0xB2, 0xB3, 0xB4, 0xB5, 0xB6, 0xB7, 0xB8, 0xB9, 0xBA, 0xC2, 0xC3, 0xC4, 0xC5,
    0xC6, 0xC7, 0xC8, 0xC9, 0xCA, 0xD2, 0xD3, 0xD4, 0xD5, 0xD6, 0xD7, 0xD8, 0xD9, 0xDA, 0xE1, 0xE2,
    0xE3, 0xE4, 0xE5, 0xE6, 0xE7, 0xE8, 0xE9, 0xEA, 0xF1, 0xF2, 0xF3, 0xF4, 0xF5, 0xF6, 0xF7, 0xF8,
    0xF9, 0xFA,
];
const AC_CHROMA_BITS: [u8; 16] = [0, 2, 1, 2, 4, 4, 3, 4, 7, 5, 4, 4, 0, 1, 2, 0x77];
#[rustfmt::skip]
const AC_CHROMA_VALUES: [u8; 162] = [
    0x00, 0x01, 0x02, 0x03, 0x11, 0x04, 0x05, 0x21, 0x31, 0x06, 0x12, 0x41, 0x51, 0x07, 0x61, 0x71,
    0x13, 0x22, 0x32, 0x81, 0x08, 0x14, 0x42, 0x91, 0xA1, 0xB1, 0xC1, 0x09, 0x23, 0x33, 0x52, 0xF0,
    0x15, 0x62, 0x72, 0xD1, 0x0A, 0x16, 0x24, 0x34, 0xE1, 0x25, 0xF1, 0x17, 0x18, 0x19, 0x1A, 0x26,
    0x27, 0x28, 0x29, 0x2A, 0x35, 0x36, 0x37, 0x38, 0x39, 0x3A, 0x43, 0x44, 0x45, 0x46, 0x47, 0x48,
    0x49, 0x4A, 0x53, 0x54, 0x55, 0x56, 0x57, 0x58, 0x59, 0x5A, 0x63, 0x64, 0x65, 0x66, 0x67, 0x68,
    0x69, 0x6A, 0x73, 0x74, 0x75, 0x76, 0x77, 0x78, 0x79, 0x7A, 0x82, 0x83, 0x84, 0x85, 0x86, 0x87,
    0x88, 0x89, 0x8A, 0x92, 0x93, 0x94, 0x95, 0x96, 0x97, 0x98, 0x99, 0x9A, 0xA2, 0xA3, 0xA4, 0xA5,
    0xA6, 0xA7, 0xA8, 0xA9, 0xAA, 0xB2, 0xB3, 0xB4, 0xB5, 0xB6, 0xB7, 0xB8, 0xB9, 0xBA, 0xC2, 0xC3,
    0xC4, 0xC5, 0xC6, 0xC7, 0xC8, 0xC9, 0xCA, 0xD2, 0xD3, 0xD4, 0xD5, 0xD6, 0xD7, 0xD8, 0xD9, 0xDA,
    0xE2, 0xE3, 0xE4, 0xE5, 0xE6, 0xE7, 0xE8, 0xE9, 0xEA, 0xF2, 0xF3, 0xF4, 0xF5, 0xF6, 0xF7, 0xF8,
    0xF9, 0xFA,
];
/// AAN scale factors `cos(kπ/16)·√2` (k > 0), libjpeg's `aanscalefactor`.
const AAN: [f64; 8] = [
    1.0,
    1.387_039_845,
    1.306_562_965,
    1.175_875_602,
    1.0,
    0.785_694_958,
    0.541_196_100,
    0.275_899_379,
];

/// Errors: images must be non-empty, at most 65535 px a side, with matching buffer sizes.
fn check(width: u32, height: u32, len: usize, channels: usize) -> Result<(), String> {
    let want = width as usize * height as usize * channels;
    if width == 0 || height == 0 || width > 65535 || height > 65535 || len != want {
        return Err(format!("JPEG: {len} bytes for a {width}×{height}×{channels} image"));
    }
    Ok(())
}

/// A Huffman table as (code, length) per symbol.
struct Huffman {
    code: [u16; 256],
    size: [u8; 256],
}

impl Huffman {
    /// Canonical codes from the counts per length and the symbols (JPEG Annex C).
    fn new(bits: &[u8; 16], values: &[u8]) -> Huffman {
        let mut h = Huffman { code: [0; 256], size: [0; 256] };
        let mut code = 0u16;
        let mut k = 0;
        for (len, &n) in bits.iter().enumerate() {
            for _ in 0..n {
                h.code[values[k] as usize] = code;
                h.size[values[k] as usize] = len as u8 + 1;
                code += 1;
                k += 1;
            }
            code <<= 1;
        }
        h
    }
}

/// MSB-first bit writer with JPEG byte stuffing (0xFF → 0xFF 0x00).
struct Bits {
    out: Vec<u8>,
    acc: u64,
    n: u32,
}

impl Bits {
    #[inline(always)]
    fn put(&mut self, value: u32, len: u32) {
        self.acc = (self.acc << len) | u64::from(value & ((1u32 << len) - 1));
        self.n += len;
        while self.n >= 8 {
            self.n -= 8;
            let b = (self.acc >> self.n) as u8;
            self.out.push(b);
            if b == 0xFF {
                self.out.push(0);
            }
        }
    }
    fn finish(mut self) -> Vec<u8> {
        if self.n > 0 {
            let pad = 8 - self.n;
            self.put((1 << pad) - 1, pad);
        }
        self.out
    }
}

/// Quantisation of one component: the table (natural order) and the multipliers that fold the
/// AAN output scaling into the division.
struct Quant {
    table: [u8; 64],
    mul: [f32; 64],
    /// `mul` in zigzag order.
    mul_zz: [f32; 64],
}

impl Quant {
    fn new(base: &[u8; 64], quality: u8) -> Quant {
        let q = u32::from(quality.clamp(1, 100));
        let scale = if q < 50 { 5000 / q } else { 200 - 2 * q };
        let mut table = [0u8; 64];
        let mut mul = [0f32; 64];
        for i in 0..64 {
            table[i] = ((u32::from(base[i]) * scale + 50) / 100).clamp(1, 255) as u8;
            let (r, c) = (i / 8, i % 8);
            mul[i] = (1.0 / (f64::from(table[i]) * AAN[r] * AAN[c] * 8.0)) as f32;
        }
        Quant { table, mul, mul_zz: ZIGZAG.map(|z| mul[z]) }
    }
}

/// One entropy-coded component: its tables and DC predictor.
struct Channel<'a> {
    quant: &'a Quant,
    dc: &'a Huffman,
    ac: &'a Huffman,
    prev: i32,
}

/// libjpeg's `jfdctflt`: in-place 2-D AAN DCT of level-shifted samples (outputs scaled by
/// `8 · AAN[r] · AAN[c]`): the row pass, then the column pass. Each pass runs the eight 1-D
/// transforms side by side, one per SIMD lane ([`Lanes`]); the arithmetic per coefficient is
/// exactly the scalar one, so the output is the same.
fn fdct(d: &mut [f32; 64]) {
    // Lane k of vector c holds row k's sample c: the row pass transforms every row at once.
    let cols: [Lanes; 8] = std::array::from_fn(|c| Lanes(std::array::from_fn(|k| d[8 * k + c])));
    let rows = dct8(cols);
    // Lane c of vector k holds column c's entry k of the row-pass output.
    let t: [Lanes; 8] = std::array::from_fn(|k| Lanes(std::array::from_fn(|c| rows[c].0[k])));
    for (j, v) in dct8(t).into_iter().enumerate() {
        d[8 * j..8 * j + 8].copy_from_slice(&v.0);
    }
}

/// Eight f32 lanes with element-wise arithmetic (the compiler maps it to SIMD registers).
#[derive(Clone, Copy)]
struct Lanes([f32; 8]);

impl std::ops::Add for Lanes {
    type Output = Lanes;
    #[inline(always)]
    fn add(self, o: Lanes) -> Lanes {
        Lanes(std::array::from_fn(|i| self.0[i] + o.0[i]))
    }
}

impl std::ops::Sub for Lanes {
    type Output = Lanes;
    #[inline(always)]
    fn sub(self, o: Lanes) -> Lanes {
        Lanes(std::array::from_fn(|i| self.0[i] - o.0[i]))
    }
}

impl std::ops::Mul<f32> for Lanes {
    type Output = Lanes;
    #[inline(always)]
    fn mul(self, k: f32) -> Lanes {
        Lanes(self.0.map(|x| x * k))
    }
}

/// One 8-point AAN pass over eight transforms at once (lane-wise).
#[inline(always)]
fn dct8(x: [Lanes; 8]) -> [Lanes; 8] {
    let (t0, t7) = (x[0] + x[7], x[0] - x[7]);
    let (t1, t6) = (x[1] + x[6], x[1] - x[6]);
    let (t2, t5) = (x[2] + x[5], x[2] - x[5]);
    let (t3, t4) = (x[3] + x[4], x[3] - x[4]);
    let (t10, t13) = (t0 + t3, t0 - t3);
    let (t11, t12) = (t1 + t2, t1 - t2);
    let z1 = (t12 + t13) * std::f32::consts::FRAC_1_SQRT_2;
    let (o10, o11, o12) = (t4 + t5, t5 + t6, t6 + t7);
    let z5 = (o10 - o12) * 0.382_683_43;
    let z2 = o10 * 0.541_196_1 + z5;
    let z4 = o12 * 1.306_563 + z5;
    let z3 = o11 * std::f32::consts::FRAC_1_SQRT_2;
    let (z11, z13) = (t7 + z3, t7 - z3);
    [t10 + t11, z11 + z4, t13 + z1, z13 - z2, t10 - t11, z13 + z2, t13 - z1, z11 - z4]
}

/// Round to nearest (ties to even) for |x| < 2²²: adding 1.5 · 2²³ leaves the integer in the
/// mantissa (no float → int conversion, no libm call).
#[inline(always)]
fn round_q(x: f32) -> i32 {
    (x + 12_582_912.0).to_bits() as i32 - 0x4B40_0000
}

/// Bits needed for |v| (JPEG magnitude category).
#[inline(always)]
fn category(v: i32) -> u32 {
    32 - v.unsigned_abs().leading_zeros()
}

/// Transforms, quantises and entropy-codes one block of samples (0..255 range, any float).
fn encode_block(block: &mut [f32; 64], ch: &mut Channel, bits: &mut Bits) {
    // Quantised coefficients in zigzag order, and a bit per non-zero AC coefficient.
    let mut q = [0i32; 64];
    let first = block[0];
    if block.iter().all(|&v| v == first) {
        // Constant block: the DCT has exactly one non-zero output, 64 · (v − 128).
        q[0] = round_q(64.0 * (first - 128.0) * ch.quant.mul[0]);
    } else {
        for v in block.iter_mut() {
            *v -= 128.0;
        }
        fdct(block);
        for ((q, &z), &m) in q.iter_mut().zip(&ZIGZAG).zip(&ch.quant.mul_zz) {
            *q = round_q(block[z] * m);
        }
    }
    let diff = q[0] - ch.prev;
    ch.prev = q[0];
    let n = category(diff);
    bits.put(u32::from(ch.dc.code[n as usize]), u32::from(ch.dc.size[n as usize]));
    if n > 0 {
        bits.put((if diff < 0 { diff - 1 } else { diff }) as u32, n);
    }
    let mut nonzero = 0u64;
    for (k, &v) in q.iter().enumerate().skip(1) {
        nonzero |= u64::from(v != 0) << k;
    }
    // Walk the non-zero coefficients; the gaps are the zero runs.
    let mut last = 0u32;
    while nonzero != 0 {
        let k = nonzero.trailing_zeros();
        nonzero &= nonzero - 1;
        let mut run = k - last - 1;
        while run > 15 {
            bits.put(u32::from(ch.ac.code[0xF0]), u32::from(ch.ac.size[0xF0]));
            run -= 16;
        }
        let v = q[k as usize];
        let n = category(v);
        let sym = ((run << 4) | n) as usize;
        bits.put(u32::from(ch.ac.code[sym]), u32::from(ch.ac.size[sym]));
        bits.put((if v < 0 { v - 1 } else { v }) as u32, n);
        last = k;
    }
    if last < 63 {
        bits.put(u32::from(ch.ac.code[0]), u32::from(ch.ac.size[0]));
    }
}

fn segment(out: &mut Vec<u8>, marker: u8, body: &[u8]) {
    out.extend_from_slice(&[0xFF, marker]);
    out.extend_from_slice(&((body.len() + 2) as u16).to_be_bytes());
    out.extend_from_slice(body);
}

/// Headers up to and including SOS. `comps`: (id, sampling `H<<4|V`, table index).
fn headers(width: u32, height: u32, comps: &[(u8, u8, u8)], quants: &[&Quant]) -> Vec<u8> {
    let mut out = vec![0xFF, 0xD8];
    segment(&mut out, 0xE0, b"JFIF\0\x01\x01\x00\x00\x01\x00\x01\x00\x00");
    let mut dqt = Vec::new();
    for (i, q) in quants.iter().enumerate() {
        dqt.push(i as u8);
        dqt.extend(ZIGZAG.iter().map(|&z| q.table[z]));
    }
    segment(&mut out, 0xDB, &dqt);
    let mut sof = vec![8];
    sof.extend_from_slice(&(height as u16).to_be_bytes());
    sof.extend_from_slice(&(width as u16).to_be_bytes());
    sof.push(comps.len() as u8);
    for &(id, s, t) in comps {
        sof.extend_from_slice(&[id, s, t]);
    }
    segment(&mut out, 0xC0, &sof);
    let tables: [(u8, &[u8; 16], &[u8]); 4] = [
        (0x00, &DC_LUMA_BITS, &DC_VALUES),
        (0x10, &AC_LUMA_BITS, &AC_LUMA_VALUES),
        (0x01, &DC_CHROMA_BITS, &DC_VALUES),
        (0x11, &AC_CHROMA_BITS, &AC_CHROMA_VALUES),
    ];
    let mut dht = Vec::new();
    for (class, b, v) in &tables[..if comps.len() == 1 { 2 } else { 4 }] {
        dht.push(*class);
        dht.extend_from_slice(*b);
        dht.extend_from_slice(v);
    }
    segment(&mut out, 0xC4, &dht);
    let mut sos = vec![comps.len() as u8];
    for &(id, _, t) in comps {
        sos.extend_from_slice(&[id, (t << 4) | t]);
    }
    sos.extend_from_slice(&[0, 63, 0]);
    segment(&mut out, 0xDA, &sos);
    out
}

/// Copies the 8×8 block at `(x0, y0)` of a plane, replicating the last row/column past the edge
/// (also for blocks that start past it).
#[inline(always)]
fn load(plane: &[f32], w: usize, h: usize, x0: usize, y0: usize, b: &mut [f32; 64]) {
    for r in 0..8 {
        let row = &plane[(y0 + r).min(h - 1) * w..][..w];
        if x0 + 8 <= w {
            b[8 * r..8 * r + 8].copy_from_slice(&row[x0..x0 + 8]);
        } else {
            for c in 0..8 {
                b[8 * r + c] = row[(x0 + c).min(w - 1)];
            }
        }
    }
}

/// Encodes 8-bit grayscale (`width · height` bytes) as a baseline JPEG at `quality` (1–100).
pub fn encode_gray(width: u32, height: u32, gray: &[u8], quality: u8) -> Result<Vec<u8>, String> {
    check(width, height, gray.len(), 1)?;
    let quant = Quant::new(&LUMA_Q, quality);
    let (dc, ac) =
        (Huffman::new(&DC_LUMA_BITS, &DC_VALUES), Huffman::new(&AC_LUMA_BITS, &AC_LUMA_VALUES));
    let out = headers(width, height, &[(1, 0x11, 0)], &[&quant]);
    let mut bits = Bits { out, acc: 0, n: 0 };
    let mut ch = Channel { quant: &quant, dc: &dc, ac: &ac, prev: 0 };
    let (w, h) = (width as usize, height as usize);
    let plane: Vec<f32> = gray.iter().map(|&v| f32::from(v)).collect();
    let mut b = [0f32; 64];
    for y0 in (0..h).step_by(8) {
        for x0 in (0..w).step_by(8) {
            load(&plane, w, h, x0, y0, &mut b);
            encode_block(&mut b, &mut ch, &mut bits);
        }
    }
    let mut out = bits.finish();
    out.extend_from_slice(&[0xFF, 0xD9]);
    Ok(out)
}

/// Encodes interleaved RGB (`3 · width · height` bytes) as a baseline YCbCr 4:2:0 JPEG at
/// `quality` (1–100). Chroma is the mean of each 2×2 pixel block (edges replicated).
pub fn encode_rgb(width: u32, height: u32, rgb: &[u8], quality: u8) -> Result<Vec<u8>, String> {
    check(width, height, rgb.len(), 3)?;
    let (w, h) = (width as usize, height as usize);
    // JFIF full-range YCbCr; chroma from the mean RGB of each 2×2 block (the transform is
    // linear, so this is the mean of the pixels' chroma).
    let y: Vec<f32> = rgb
        .chunks_exact(3)
        .map(|p| 0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2]))
        .collect();
    let (cw, chh) = (w.div_ceil(2), h.div_ceil(2));
    let (mut cb, mut cr) = (vec![0f32; cw * chh], vec![0f32; cw * chh]);
    for v in 0..chh {
        let (r0, r1) = (2 * v, (2 * v + 1).min(h - 1));
        let (top, bottom) =
            (&rgb[3 * r0 * w..3 * (r0 + 1) * w], &rgb[3 * r1 * w..3 * (r1 + 1) * w]);
        let (cb_row, cr_row) = (&mut cb[v * cw..(v + 1) * cw], &mut cr[v * cw..(v + 1) * cw]);
        for (u, (cb, cr)) in cb_row.iter_mut().zip(cr_row.iter_mut()).enumerate() {
            let (c0, c1) = (2 * u, (2 * u + 1).min(w - 1));
            let px = |row: &[u8], c: usize| -> [f32; 3] {
                let p = &row[3 * c..3 * c + 3];
                [f32::from(p[0]), f32::from(p[1]), f32::from(p[2])]
            };
            // Summed in the order (r0, c0), (r0, c1), (r1, c0), (r1, c1).
            let q = [px(top, c0), px(top, c1), px(bottom, c0), px(bottom, c1)];
            let m: [f32; 3] = std::array::from_fn(|k| 0.0 + q[0][k] + q[1][k] + q[2][k] + q[3][k]);
            let [r, g, b] = m.map(|x| 0.25 * x);
            *cb = -0.168_736 * r - 0.331_264 * g + 0.5 * b + 128.0;
            *cr = 0.5 * r - 0.418_688 * g - 0.081_312 * b + 128.0;
        }
    }
    let (ql, qc) = (Quant::new(&LUMA_Q, quality), Quant::new(&CHROMA_Q, quality));
    let (dl, al) =
        (Huffman::new(&DC_LUMA_BITS, &DC_VALUES), Huffman::new(&AC_LUMA_BITS, &AC_LUMA_VALUES));
    let (dch, ach) = (
        Huffman::new(&DC_CHROMA_BITS, &DC_VALUES),
        Huffman::new(&AC_CHROMA_BITS, &AC_CHROMA_VALUES),
    );
    let out = headers(width, height, &[(1, 0x22, 0), (2, 0x11, 1), (3, 0x11, 1)], &[&ql, &qc]);
    let mut bits = Bits { out, acc: 0, n: 0 };
    let mut chans = [
        Channel { quant: &ql, dc: &dl, ac: &al, prev: 0 },
        Channel { quant: &qc, dc: &dch, ac: &ach, prev: 0 },
        Channel { quant: &qc, dc: &dch, ac: &ach, prev: 0 },
    ];
    let mut b = [0f32; 64];
    for my in (0..h).step_by(16) {
        for mx in (0..w).step_by(16) {
            for (dy, dx) in [(0, 0), (0, 8), (8, 0), (8, 8)] {
                // Blocks past the edge (partial MCUs) repeat the edge pixels.
                load(&y, w, h, mx + dx, my + dy, &mut b);
                encode_block(&mut b, &mut chans[0], &mut bits);
            }
            for (plane, ch) in [(&cb, 1), (&cr, 2)] {
                load(plane, cw, chh, mx / 2, my / 2, &mut b);
                encode_block(&mut b, &mut chans[ch], &mut bits);
            }
        }
    }
    let mut out = bits.finish();
    out.extend_from_slice(&[0xFF, 0xD9]);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode(bytes: &[u8]) -> image::DynamicImage {
        assert_eq!(image::guess_format(bytes).unwrap(), image::ImageFormat::Jpeg);
        image::load_from_memory_with_format(bytes, image::ImageFormat::Jpeg).unwrap()
    }

    fn psnr(a: &[u8], b: &[u8]) -> f64 {
        let mse = a.iter().zip(b).map(|(&x, &y)| (x as f64 - y as f64).powi(2)).sum::<f64>()
            / a.len() as f64;
        10.0 * (255.0f64 * 255.0 / mse.max(1e-12)).log10()
    }

    /// A smooth colour gradient, with flat-shaded patches (sharp colour edges, like the
    /// simulator's renders) when `patches`.
    fn test_rgb(w: usize, h: usize, patches: bool) -> Vec<u8> {
        let mut v = Vec::with_capacity(3 * w * h);
        for y in 0..h {
            for x in 0..w {
                let patch = if patches { ((x / 13) + (y / 9)) % 3 } else { 0 };
                v.push((40 + (x * 150) / w + 30 * patch) as u8);
                v.push((60 + (y * 120) / h) as u8);
                v.push((200 - (x + y) * 100 / (w + h) - 20 * patch) as u8);
            }
        }
        v
    }

    #[test]
    fn colour_decodes_to_the_input() {
        for (w, h) in [(64usize, 48usize), (37, 23), (1, 1), (17, 16)] {
            // Smooth content is near-lossless at quality 95; sharp colour edges lose some
            // chroma to the 4:2:0 subsampling (~32 dB here, as libjpeg's default would).
            for (patches, min_db) in [(false, 42.0), (true, 30.0)] {
                let rgb = test_rgb(w, h, patches);
                let bytes = encode_rgb(w as u32, h as u32, &rgb, QUALITY).unwrap();
                // Baseline DCT frame marker.
                assert!(bytes.windows(2).any(|m| m == [0xFF, 0xC0]));
                let img = decode(&bytes).to_rgb8();
                assert_eq!(img.dimensions(), (w as u32, h as u32));
                let p = psnr(img.as_raw(), &rgb);
                assert!(p > min_db, "{w}x{h} patches {patches}: PSNR {p:.1} dB");
            }
        }
        // Same input, same bytes.
        let rgb = test_rgb(40, 30, true);
        assert_eq!(encode_rgb(40, 30, &rgb, 95).unwrap(), encode_rgb(40, 30, &rgb, 95).unwrap());
        assert!(encode_rgb(40, 30, &rgb[1..], 95).is_err());
    }

    #[test]
    fn masks_survive_thresholding_and_flat_blocks_are_exact() {
        let (w, h) = (53usize, 41usize);
        let m: Vec<u8> = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f64 - 25.0, (i / w) as f64 - 19.0);
                if x * x + y * y < 200.0 { 255 } else { 0 }
            })
            .collect();
        let img = decode(&encode_gray(w as u32, h as u32, &m, QUALITY).unwrap()).to_luma8();
        assert_eq!(img.dimensions(), (w as u32, h as u32));
        let same = img.as_raw().iter().zip(&m).filter(|(a, b)| (**a > 127) == (**b > 127)).count();
        assert_eq!(same, w * h, "thresholded mask differs");
        let flat = vec![200u8; 16 * 16];
        let back = decode(&encode_gray(16, 16, &flat, QUALITY).unwrap()).to_luma8();
        assert!(back.as_raw().iter().all(|&v| v.abs_diff(200) <= 1));
    }

    #[test]
    fn quantiser_rounding_is_to_nearest() {
        for (x, r) in [
            (0.4f32, 0),
            (0.6, 1),
            (-0.6, -1),
            (2.5, 2),
            (3.5, 4),
            (-1016.2, -1016),
            (2047.7, 2048),
        ] {
            assert_eq!(round_q(x), r, "{x}");
        }
    }

    #[test]
    fn constant_block_shortcut_equals_the_dct() {
        for v in [0.0f32, 255.0, 131.7] {
            let mut b = [v - 128.0; 64];
            fdct(&mut b);
            assert_eq!(b[0], 64.0 * (v - 128.0));
            assert!(b[1..].iter().all(|&c| c == 0.0));
        }
    }
}
