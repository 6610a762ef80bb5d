#line 2 "ocean.cl"
/* ocean.cl: the per-frame kernels of the Tessendorf ocean (host/ocean.c, conventions in
 * host/ocean.h).
 *
 * ocean_spectrum: one work-item per wave vector (FFT order, index j*N + i, mode n = i for
 *   i < N/2 else i - N); From: h0 pairs (h0(K), conj(h0(-K))) and w(K) baked by the host;
 *   To: four packed complex spectra (f1 + i f2) for the backward FFT, each multiplied by
 *   (-1)^(n+m) so that the FFT output sample i is the field at x = (i - N/2) L/N.
 * ocean_assemble: one work-item per grid point; From: the four transformed fields; To:
 *   disp (-lambda Dx, h, -lambda Dz, J), the unit normal, and the slopes (hx, hz).
 * No per-frame value is a -D: N, time, lambda and dk are arguments.
 */

typedef float2 cplx;

static cplx c_mul(cplx a, cplx b) { return (cplx)(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x); }
static cplx c_i(cplx a) { return (cplx)(-a.y, a.x); } /* i * a */

__kernel void ocean_spectrum(__global const float4 *h0, __global const float *omega,
                             __global float2 *spec, uint n, float dk, float time_s,
                             uint packed) {
  uint gid = get_global_id(0);
  uint nn = n * n;
  if (gid >= nn) return;
  uint i = gid % n, j = gid / n;
  int mi = i < n / 2 ? (int)i : (int)i - (int)n;
  int mj = j < n / 2 ? (int)j : (int)j - (int)n;
  float kx = dk * (float)mi, kz = dk * (float)mj;
  float k = sqrt(kx * kx + kz * kz);
  float4 hp = h0[gid];
  float c, s = sincos(omega[gid] * time_s, &c);
  /* h~ = h0 e^{iwt} + conj(h0(-K)) e^{-iwt} */
  cplx h = c_mul(hp.xy, (cplx)(c, s)) + c_mul(hp.zw, (cplx)(c, -s));
  if (((i + j) & 1u) != 0u) h = -h;
  float ikx = k > 0.0f ? kx / k : 0.0f, ikz = k > 0.0f ? kz / k : 0.0f;
  cplx hx = c_i(h) * kx, hz = c_i(h) * kz;        /* i K h~ */
  cplx dx = -c_i(h) * ikx, dz = -c_i(h) * ikz;    /* -i K^ h~ */
  cplx dxx = h * (kx * ikx), dzz = h * (kz * ikz), dxz = h * (kx * ikz);
  spec[gid] = packed ? h + c_i(hx) : h;
  spec[nn + gid] = hz + c_i(dxx);
  spec[2 * nn + gid] = dx + c_i(dz);
  spec[3 * nn + gid] = dzz + c_i(dxz);
}

__kernel void ocean_assemble(__global const float2 *fld, __global float4 *disp,
                             __global float4 *nrm, __global float2 *slope, uint n,
                             float lambda) {
  uint gid = get_global_id(0);
  uint nn = n * n;
  if (gid >= nn) return;
  float2 a = fld[gid], b = fld[nn + gid], d = fld[2 * nn + gid], e = fld[3 * nn + gid];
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
