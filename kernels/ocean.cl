#line 2 "ocean.cl"
/* ocean.cl: the per-frame kernels of the Tessendorf ocean (host/ocean.c, conventions in
 * host/ocean.h).
 *
 * ocean_spectrum: one work-item per wave vector, in FFT order (index j*N + i for x mode
 *   column i, z mode row j, mode n = i for i < N/2 else i - N), or with `transposed` in the
 *   transposed order i*N + j of the host's plan (whose transposed result then comes out in
 *   the normal j*N + i order); From: h0 pairs
 *   (h0(K), conj(h0(-K))) and w(K) baked by the host in that order; To: four packed complex
 *   spectra (f1 + i f2) for the backward FFT, each multiplied by (-1)^(n+m) so that the FFT
 *   output sample i is the field at x = (i - N/2) L/N.
 * ocean_assemble: one work-item per grid point; From: the four transformed fields; To:
 *   disp (-lambda Dx, h, -lambda Dz, J), the unit normal, and the slopes (hx, hz).
 * No per-frame value is a -D: N, time, lambda and dk are arguments.
 */

typedef float2 cplx;

static cplx c_i(cplx a) { return (cplx)(-a.y, a.x); } /* i * a */

__kernel void ocean_spectrum(__global const float4 *h0, __global const float *omega,
                             __global float2 *spec, uint n, float dk, float time_s,
                             uint packed, uint slots, uint transposed) {
  uint gid = get_global_id(0);
  uint nn = n * n;
  if (gid >= nn) return;
  uint fast = gid & (n - 1u), slow = gid / n; /* n is a power of two */
  uint i = transposed ? slow : fast, j = transposed ? fast : slow;
  int mi = (int)i - (int)(i >= n / 2 ? n : 0u);
  int mj = (int)j - (int)(j >= n / 2 ? n : 0u);
  float kx = dk * (float)mi, kz = dk * (float)mj;
  float k2 = kx * kx + kz * kz;
  float rk = k2 > 0.0f ? rsqrt(k2) : 0.0f; /* 1/k, 0 at DC */
  float4 hp = h0[gid];
  float c, s = sincos(omega[gid] * time_s, &c);
  /* h~ = h0 e^{iwt} + conj(h0(-K)) e^{-iwt}, times (-1)^(i+j) */
  float sg = ((i + j) & 1u) ? -1.0f : 1.0f;
  float hr = sg * ((hp.x + hp.z) * c - (hp.y - hp.w) * s);
  float hi = sg * ((hp.y + hp.w) * c + (hp.x - hp.z) * s);
  cplx h = (cplx)(hr, hi), ih = (cplx)(-hi, hr); /* h~ and i h~ */
  float ikx = kx * rk, ikz = kz * rk;
  /* slopes i K h~; displacement -i K^ h~; its derivatives K K^ h~ */
  cplx hx = ih * kx, hz = ih * kz, dx = -ih * ikx, dz = -ih * ikz;
  cplx dxx = h * (kx * ikx), dzz = h * (kz * ikz), dxz = h * (kx * ikz);
  spec[gid] = packed ? h + c_i(hx) : h;
  spec[nn + gid] = hz + c_i(dxx);
  if (slots == 2u) return; /* lambda == 0: displacements are not transformed */
  spec[2 * nn + gid] = dx + c_i(dz);
  spec[3 * nn + gid] = dzz + c_i(dxz);
}

__kernel void ocean_assemble(__global const float2 *fld, __global float4 *disp,
                             __global float4 *nrm, __global float2 *slope, uint n,
                             float lambda) {
  uint gid = get_global_id(0);
  uint nn = n * n;
  if (gid >= nn) return;
  float2 a = fld[gid], b = fld[nn + gid];
  /* lambda == 0: transforms 2 and 3 were skipped (their contents are stale) */
  float2 d = lambda != 0.0f ? fld[2 * nn + gid] : (float2)(0.0f);
  float2 e = lambda != 0.0f ? fld[3 * nn + gid] : (float2)(0.0f);
  float h = a.x, hx = a.y, hz = b.x, dxx = b.y, dx = d.x, dz = d.y, dzz = e.x, dxz = e.y;
  /* vertex p = (x - lambda Dx, h, z - lambda Dz) */
  float jxx = 1.0f - lambda * dxx, jzz = 1.0f - lambda * dzz, jxz = -lambda * dxz;
  float jac = jxx * jzz - jxz * jxz;
  float3 nv;
  if (lambda == 0.0f) {
    nv = (float3)(-hx, 1.0f, -hz);
  } else {
    float3 tx = (float3)(jxx, hx, jxz); /* dp/dx */
    float3 tz = (float3)(jxz, hz, jzz); /* dp/dz */
    nv = cross(tz, tx);
  }
  float len = length(nv);
  nv = (len > 1e-30f && isfinite(len)) ? nv / len : (float3)(0.0f, 1.0f, 0.0f);
  disp[gid] = (float4)(-lambda * dx, h, -lambda * dz, jac);
  nrm[gid] = (float4)(nv, 0.0f);
  slope[gid] = (float2)(hx, hz);
}
