/* rng.h: counter-based random numbers. Every random number is a pure function of
 * (seed, pixel or photon index, sample/pass, dimension), so a seed gives the same image on
 * every run, in any work order, on any device.
 *  - rng_u4: pcg4d (Jarzynski & Olano 2020, "Hash Functions for GPU Rendering") on the
 *    4-tuple, giving four 32-bit values; rng_float turns 24 bits into [0,1).
 *  - rng_cmj: Kensler's correlated multi-jittered sample s of N (2013): stratified in 2-D
 *    for any N, used for the pixel positions so the passes of a pixel cover its area.
 *  - rng_stratum, rng_hilbert, rng_curve_point: 1-D stratified samples mapped along a
 *    Hilbert curve, for the photon emission order (photon_trace.cl). */
#ifndef WL_RNG_H
#define WL_RNG_H

static inline uint4 rng_pcg4d(uint4 v) {
  v = v * 1664525u + 1013904223u;
  v.x += v.y * v.w; v.y += v.z * v.x; v.z += v.x * v.y; v.w += v.y * v.z;
  v ^= v >> 16u;
  v.x += v.y * v.w; v.y += v.z * v.x; v.z += v.x * v.y; v.w += v.y * v.z;
  return v;
}

static inline float rng_float(uint x) { return (float)(x >> 8) * (1.0f / 16777216.0f); }

/* Four uniforms in [0,1) for (a, b, c, d): the caller puts index, sample, seed and
 * dimension in the four slots. */
static inline float4 rng_u4(uint a, uint b, uint c, uint d) {
  uint4 h = rng_pcg4d((uint4)(a, b, c, d));
  return (float4)(rng_float(h.x), rng_float(h.y), rng_float(h.z), rng_float(h.w));
}

static inline uint rng_hash(uint x) { /* lowbias32 (Wellons) */
  x ^= x >> 16; x *= 0x7feb352du; x ^= x >> 15; x *= 0x846ca68bu; x ^= x >> 16;
  return x;
}

/* Kensler's hash-based permutation of [0, l) (cycle walking over the next power of two). */
static inline uint rng_permute(uint i, uint l, uint p) {
  uint w = l - 1u;
  w |= w >> 1; w |= w >> 2; w |= w >> 4; w |= w >> 8; w |= w >> 16;
  do {
    i ^= p; i *= 0xe170893du; i ^= p >> 16; i ^= (i & w) >> 4; i ^= p >> 8; i *= 0x0929eb3fu;
    i ^= p >> 23; i ^= (i & w) >> 1; i *= 1u | p >> 27; i *= 0x6935fa69u; i ^= (i & w) >> 11;
    i *= 0x74dcb303u; i ^= (i & w) >> 2; i *= 0x9e501cc3u; i ^= (i & w) >> 2; i *= 0xc860a3dfu;
    i &= w; i ^= i >> 5;
  } while (i >= l);
  return (i + p) % l;
}

/* Even bits of x (bit 2j) packed into bit j. */
static inline uint rng_even_bits(uint x) {
  x &= 0x55555555u;
  x = (x | (x >> 1)) & 0x33333333u;
  x = (x | (x >> 2)) & 0x0f0f0f0fu;
  x = (x | (x >> 4)) & 0x00ff00ffu;
  return (x | (x >> 8)) & 0x0000ffffu;
}

/* Cell (x, y) of [0, 2^order)^2 (order <= 15) that is the d-th (d < 4^order) along a Hilbert
 * curve: consecutive d are edge-adjacent cells and every cell is one d, so a uniform d gives a
 * uniform cell. Branch-free, from the top digit down: base-4 digit q = 2a + b of d goes to the
 * quadrant (a, a ^ b) of the U-shaped base pattern (0,0) (0,1) (1,1) (1,0), then transposed
 * and/or mirrored (x, y -> 1-x, 1-y) by the digits above it: digit 0 transposes the sub-curve
 * below it, digit 3 transposes and mirrors it. Both commute and are involutions, so a digit's
 * transform is the xor of those of all higher digits: a prefix xor over 2-bit groups.
 * tests/test_sampling.c walks the whole order-12 curve. */
static inline uint2 rng_hilbert(uint d, int order) {
  uint m = 0x55555555u & ((1u << (2 * order)) - 1u);
  uint a = (d >> 1) & m, b = d & m;
  uint t = ((a & b) << 1) | (~(a ^ b) & m); /* per group: mirror bit, transpose bit */
  t ^= t >> 2;
  t ^= t >> 4;
  t ^= t >> 8;
  t ^= t >> 16;
  t >>= 2; /* exclusive: the digits above */
  uint sw = t & m, mir = (t >> 1) & m, x = a, y = a ^ b;
  uint xs = ((x & ~sw) | (y & sw)) ^ mir, ys = ((y & ~sw) | (x & sw)) ^ mir;
  return (uint2)(rng_even_bits(xs), rng_even_bits(ys));
}

/* Sample i of n stratified ones: u in [i/n, (i+1)/n) (rounded down to rng_float's 24 bits),
 * placed in its stratum by 32 random bits. Over all i and bits every 32-bit value of
 * n u 2^32 comes up exactly once, so the union of the n samples is exactly uniform for any n:
 * unbiased, with less variance than n independent samples. */
static inline float rng_stratum(uint i, uint n, uint bits) {
  return rng_float((uint)(((((ulong)i) << 32) | (ulong)bits) / (ulong)n));
}

/* The point at w in [0, 1) along the order-12 Hilbert curve over [0, 1)^2 (4096^2 cells),
 * jittered in its cell by two more random words: uniform for a uniform w, and nearby w give
 * nearby points. */
static inline float2 rng_curve_point(float w, uint jx, uint jy) {
  uint2 c = rng_hilbert(min((uint)(w * 16777216.0f), 16777215u), 12);
  float2 p = ((float2)((float)c.x, (float)c.y) + (float2)(rng_float(jx), rng_float(jy))) *
             (1.0f / 4096.0f);
  return fmin(p, (float2)0x1.fffffep-1f);
}

static inline float rng_randfloat(uint i, uint p) { return rng_float(rng_hash(i ^ rng_hash(p))); }

/* Sample s of n (s < n) of pattern p: a point in [0,1)^2, one per cell of an m x k grid
 * (m = floor(sqrt(n)), k = ceil(n/m)) and one per row of an n-row grid. */
static inline float2 rng_cmj(uint s, uint n, uint p) {
  uint m = (uint)sqrt((float)n);
  while ((m + 1u) * (m + 1u) <= n) ++m;
  while (m * m > n) --m;
  uint k = (n + m - 1u) / m;
  s = rng_permute(s, n, p * 0x51633e2du);
  uint sx = rng_permute(s % m, m, p * 0x68bc21ebu);
  uint sy = rng_permute(s / m, k, p * 0x02e5be93u);
  float jx = rng_randfloat(s, p * 0x967a889bu);
  float jy = rng_randfloat(s, p * 0x368cc8b7u);
  float x = ((float)sx + ((float)sy + jx) / (float)k) / (float)m;
  float y = ((float)s + jy) / (float)n;
  return (float2)(fmin(x, 0x1.fffffep-1f), fmin(y, 0x1.fffffep-1f));
}
#endif
