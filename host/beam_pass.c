/* beam_pass.c: the photon beams' stage of an sppm render in scattering media (render.h,
 * beams_*; docs/media.md, "Photon beams"). Per pass:
 *   beams_pass_begin   the first call measures the first-pass radius field r_1(x) on a pilot
 *                      set of beams (a photon trace with random numbers of its own,
 *                      beam_radius.c), unless integrator.beam_radius fixes it
 *   photon trace       ph_interact appends every photon segment in a scattering medium to the
 *                      beam store (kernels/beams.cl beam_emit); after each batch
 *                      beams_collect_batch reads them back and restores the photons' order
 *                      (key: photon index, depth), so the list is the same on every run
 *   beams_pass_end     radius r_1(x) s_i (s_i the schedule of Jarosz et al. 2011, "Progressive
 *                      photon beams", for a 1-D kernel: r_{i+1} = r_i (i + alpha) / (i + 1)),
 *                      beams cut into pieces where their boxes would be loose, the BVH
 *                      (host/beams.c wl_beam_tree), the nodes and leaf-ordered beams uploaded
 * The camera paths then gather them (pm_shade.cl, kernels/beams.cl pm_segment_beams). The
 * pieces of a beam carry its power times the transmittance to their start, so a beam cut in
 * pieces estimates exactly what the whole beam does. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "beams.h"
#include "render.h"
#include "wl_log.h"

#define BEAM_PILOT_PASS 0xfffffffeu /* the pilot's photons: random numbers of no real pass */
#define BEAM_PIECE_RADII 4.0        /* a piece's extent across its main axis, in radii */
#define BEAM_MAX_PIECES 16          /* pieces of one beam at most */

typedef struct wl_beam_pass wl_beam_pass;
struct wl_beam_pass {
  cl_mem params, store, keys_buf, count, sorted, nodes; /* device */
  size_t store_bytes, keys_bytes, sorted_bytes, nodes_bytes;
  wl_beam_params bp;
  wl_beam *list;        /* this pass's beams, photon order */
  size_t n, cap;
  wl_beam *batch;       /* one batch's read-back and its keys (2 uints each) */
  cl_uint *keys;
  uint32_t *bucket;     /* counting sort: beams a path */
  wl_beam_grid grid;
  int have_grid;
};

double beams_radius_scale(double alpha, int pass) {
  double s = 1.0;
  for (int i = 1; i <= pass; ++i) s *= ((double)i + alpha) / ((double)i + 1.0);
  return s;
}

static cl_int make_buffer(wl_renderer *r, size_t bytes, const void *host, cl_mem *b) {
  return wl_cl_buffer(r->cl, CL_MEM_READ_WRITE, bytes ? bytes : 16, host, b);
}

static cl_int write_params(wl_renderer *r) {
  wl_beam_pass *bs = r->beams;
  return clEnqueueWriteBuffer(r->cl->queue, bs->params, CL_TRUE, 0, sizeof bs->bp, &bs->bp, 0,
                              NULL, NULL);
}

/* Uploads tree t (nodes, leaf-ordered beams), growing the device buffers as needed. */
static cl_int upload_tree(wl_renderer *r, const wl_beam_tree *t) {
  cl_int err = CL_SUCCESS;
  wl_beam_pass *bs = r->beams;
  const size_t nb = t->bvh.num_nodes * sizeof *t->bvh.nodes, sb = t->count * sizeof *t->beams;
  cl_command_queue q = r->cl->queue;
  if (nb > bs->nodes_bytes) {
    wl_cl_release(r->cl, &bs->nodes, bs->nodes_bytes);
    bs->nodes_bytes = 0;
    CL_CHECK(make_buffer(r, nb, NULL, &bs->nodes));
    bs->nodes_bytes = nb;
  }
  if (sb > bs->sorted_bytes) {
    wl_cl_release(r->cl, &bs->sorted, bs->sorted_bytes);
    bs->sorted_bytes = 0;
    CL_CHECK(make_buffer(r, sb, NULL, &bs->sorted));
    bs->sorted_bytes = sb;
  }
  CL_CHECK(clEnqueueWriteBuffer(q, bs->nodes, CL_TRUE, 0, nb, t->bvh.nodes, 0, NULL, NULL));
  CL_CHECK(clEnqueueWriteBuffer(q, bs->sorted, CL_TRUE, 0, sb, t->beams, 0, NULL, NULL));
  bs->bp.count = (wl_u32)t->count;
  CL_CHECK(write_params(r));
fail:
  return err;
}

cl_int beams_open(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  wl_beam_pass *bs = calloc(1, sizeof *bs);
  if (!bs) return WL_ERR_NOMEM;
  r->beams = bs;
  const uint32_t stride = (uint32_t)r->s->max_depth;
  /* a batch's paths store at most one beam a segment: max_depth each (the staging rule) */
  const size_t cap = photon_batch(r->batch, stride) * stride;
  bs->bp.flags = WL_BEAMP_BIWEIGHT | (r->s->pm.beam_direct ? WL_BEAMP_DIRECT : 0u);
  bs->bp.cap = (wl_u32)cap;
  bs->store_bytes = cap * sizeof(wl_beam);
  bs->keys_bytes = cap * 2 * sizeof(cl_uint);
  if (!(bs->batch = malloc(bs->store_bytes)) || !(bs->keys = malloc(bs->keys_bytes)) ||
      !(bs->bucket = malloc((photon_batch(r->batch, stride) + 1) * sizeof *bs->bucket)))
    return WL_ERR_NOMEM;
  CL_CHECK(wl_cl_buffer(r->cl, CL_MEM_READ_ONLY, sizeof bs->bp, NULL, &bs->params));
  CL_CHECK(make_buffer(r, bs->store_bytes, NULL, &bs->store));
  CL_CHECK(make_buffer(r, bs->keys_bytes, NULL, &bs->keys_buf));
  CL_CHECK(make_buffer(r, sizeof(cl_uint), NULL, &bs->count));
  const cl_uint zero = 0;
  CL_CHECK(clEnqueueWriteBuffer(r->cl->queue, bs->count, CL_TRUE, 0, sizeof zero, &zero, 0,
                                NULL, NULL));
  wl_beam_tree t; /* an empty tree until the first pass */
  if ((err = wl_beam_tree_build(NULL, 0, &t))) return err;
  err = upload_tree(r, &t);
  wl_beam_tree_free(&t);
fail:
  return err;
}

void beams_close(wl_renderer *r) {
  wl_beam_pass *bs = r->beams;
  if (!bs) return;
  wl_cl_release(r->cl, &bs->params, sizeof bs->bp);
  wl_cl_release(r->cl, &bs->store, bs->store_bytes);
  wl_cl_release(r->cl, &bs->keys_buf, bs->keys_bytes);
  wl_cl_release(r->cl, &bs->count, sizeof(cl_uint));
  wl_cl_release(r->cl, &bs->sorted, bs->sorted_bytes);
  wl_cl_release(r->cl, &bs->nodes, bs->nodes_bytes);
  free(bs->list);
  free(bs->batch);
  free(bs->keys);
  free(bs->bucket);
  free(bs);
  r->beams = NULL;
}

cl_int beams_bind_trace(wl_renderer *r, cl_kernel k, int first) {
  wl_beam_pass *bs = r->beams;
  return wl_cl_args_at(k, first, 0, 4, WL_ARG(bs->params), WL_ARG(bs->store), WL_ARG(bs->keys_buf),
                       WL_ARG(bs->count));
}

cl_int beams_bind_shade(wl_renderer *r, cl_kernel k, int first) {
  wl_beam_pass *bs = r->beams;
  return wl_cl_args_at(k, first, 0, 3, WL_ARG(bs->params), WL_ARG(bs->sorted),
                       WL_ARG(bs->nodes));
}

/* Room for `more` beams on the pass's list. */
static int list_reserve(wl_beam_pass *bs, size_t more) {
  if (bs->n + more <= bs->cap) return 0;
  size_t cap = bs->cap ? bs->cap : 65536;
  while (cap < bs->n + more) cap *= 2;
  wl_beam *p = realloc(bs->list, cap * sizeof *p);
  if (!p) return -1;
  bs->list = p;
  bs->cap = cap;
  return 0;
}

/* Appends the batch's m beams in photon order: a counting sort by path (key - first), then
 * by depth within a path (its segments, fewer than max_depth). */
static cl_int append_sorted(wl_beam_pass *bs, size_t m, uint32_t first, uint32_t n) {
  if (list_reserve(bs, m)) return WL_ERR_NOMEM;
  uint32_t *b = bs->bucket;
  memset(b, 0, ((size_t)n + 1) * sizeof *b);
  for (size_t i = 0; i < m; ++i) {
    const uint32_t p = bs->keys[2 * i] - first;
    if (p >= n) return WL_ERR_ARGS; /* cannot happen: a photon of another batch */
    b[p + 1]++;
  }
  for (uint32_t p = 0; p < n; ++p) b[p + 1] += b[p];
  wl_beam *dst = bs->list + bs->n;
  uint32_t *pos = malloc(((size_t)n + 1) * sizeof *pos);
  cl_uint *dd = malloc((m ? m : 1) * sizeof *dd);
  if (!pos || !dd) {
    free(pos);
    free(dd);
    return WL_ERR_NOMEM;
  }
  memcpy(pos, b, ((size_t)n + 1) * sizeof *pos);
  for (size_t i = 0; i < m; ++i) {
    const uint32_t j = pos[bs->keys[2 * i] - first]++;
    dst[j] = bs->batch[i];
    dd[j] = bs->keys[2 * i + 1];
  }
  for (uint32_t p = 0; p < n; ++p) /* insertion sort of each path's few beams by depth */
    for (uint32_t j = b[p] + 1; j < b[p + 1]; ++j)
      for (uint32_t k = j; k > b[p] && dd[k - 1] > dd[k]; --k) {
        const wl_beam t = dst[k];
        dst[k] = dst[k - 1];
        dst[k - 1] = t;
        const cl_uint u = dd[k];
        dd[k] = dd[k - 1];
        dd[k - 1] = u;
      }
  free(pos);
  free(dd);
  bs->n += m;
  return CL_SUCCESS;
}

cl_int beams_collect_batch(wl_renderer *r, uint32_t first, uint32_t n) {
  cl_int err = CL_SUCCESS;
  wl_beam_pass *bs = r->beams;
  cl_command_queue q = r->cl->queue;
  const double t0 = wl_now();
  cl_uint m = 0;
  const cl_uint zero = 0;
  CL_CHECK(clEnqueueReadBuffer(q, bs->count, CL_TRUE, 0, sizeof m, &m, 0, NULL, NULL));
  if (m > bs->bp.cap) {
    wl_logf("photon beams: a batch made %u beams, more than the store's %u", (unsigned)m,
            (unsigned)bs->bp.cap);
    return WL_ERR_ARGS;
  }
  if (m > 0) {
    CL_CHECK(clEnqueueReadBuffer(q, bs->store, CL_TRUE, 0, m * sizeof(wl_beam), bs->batch, 0,
                                 NULL, NULL));
    CL_CHECK(clEnqueueReadBuffer(q, bs->keys_buf, CL_TRUE, 0, m * 2 * sizeof(cl_uint), bs->keys, 0,
                                 NULL, NULL));
    CL_CHECK(clEnqueueWriteBuffer(q, bs->count, CL_TRUE, 0, sizeof zero, &zero, 0, NULL, NULL));
    if ((err = append_sorted(bs, m, first, n))) return err;
  }
  r->st->beam_s += wl_now() - t0;
fail:
  return err;
}

/* The pilot: the scene's photons of one pass traced with random numbers of their own, their
 * beams measured into the radius field (beam_radius.c), then dropped. */
static cl_int pilot(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  wl_beam_pass *bs = r->beams;
  const double t0 = wl_now();
  bs->n = 0;
  if (r->s->num_lights > 0)
    CL_CHECK(photon_trace_map(r, 0, WL_PMAP_SPPM, r->s->pm.photons_per_pass, BEAM_PILOT_PASS));
  const double fallback = 0.01 * r->fp.scene_scale;
  if ((err = wl_beam_grid_build(bs->list, bs->n, r->s->pm.beam_k, fallback, &bs->grid)))
    return err;
  bs->have_grid = 1;
  bs->n = 0;
  r->st->beam_radius0 = bs->grid.ready ? bs->grid.median : fallback;
  r->st->beam_pilot_s += wl_now() - t0;
fail:
  return err;
}

cl_int beams_pass_begin(wl_renderer *r, int pass) {
  wl_beam_pass *bs = r->beams;
  (void)pass;
  if (!bs->have_grid && r->s->pm.beam_radius > 0) {
    memset(&bs->grid, 0, sizeof bs->grid);
    bs->grid.fallback = r->s->pm.beam_radius;
    bs->have_grid = 1;
    r->st->beam_radius0 = r->s->pm.beam_radius;
  }
  cl_int err = bs->have_grid ? CL_SUCCESS : pilot(r);
  bs->n = 0;
  return err;
}

/* Beam b (radius scale s) as pieces appended to out[*m]: as many as keep a piece's extent
 * across its main axis within BEAM_PIECE_RADII radii (at most BEAM_MAX_PIECES), each with the
 * power times e^{-sigma_t t0} at its start t0 and the field's radius at its middle. */
static void cut_beam(const wl_beam *b, const wl_medium *med, const wl_beam_grid *g, double s,
                     wl_beam *out, size_t *m, double *rsum) {
  const double len = b->org_len.s[3];
  double w[3], wmax = 0, mid[3];
  for (int k = 0; k < 3; ++k) {
    w[k] = b->dir_r.s[k];
    if (fabs(w[k]) > wmax) wmax = fabs(w[k]);
    mid[k] = b->org_len.s[k] + 0.5 * len * w[k];
  }
  const double r0 = wl_beam_grid_radius(g, mid) * s;
  const double across = len * sqrt(fmax(0.0, 1.0 - wmax * wmax));
  double np = ceil(across / (BEAM_PIECE_RADII * r0));
  np = np < 1 ? 1 : (np > BEAM_MAX_PIECES ? BEAM_MAX_PIECES : np);
  const int n = (int)np;
  for (int i = 0; i < n; ++i) {
    const double t0 = len * i / n, t1 = len * (i + 1) / n;
    wl_beam *p = &out[(*m)++];
    *p = *b;
    double c[3];
    for (int k = 0; k < 3; ++k) {
      p->org_len.s[k] = (float)(b->org_len.s[k] + t0 * w[k]);
      c[k] = b->org_len.s[k] + 0.5 * (t0 + t1) * w[k];
      const double st = (double)med->sigma_a.s[k] + (double)med->sigma_s.s[k];
      p->power.s[k] = (float)(b->power.s[k] * exp(-st * t0));
    }
    p->org_len.s[3] = (float)(t1 - t0);
    double rp = wl_beam_grid_radius(g, c) * s;
    if (!(rp > 1e-9)) rp = 1e-9;
    p->dir_r.s[3] = (float)rp;
    *rsum += rp;
  }
}

cl_int beams_pass_end(wl_renderer *r, int pass) {
  cl_int err = CL_SUCCESS;
  wl_beam_pass *bs = r->beams;
  const double t0 = wl_now(), s = beams_radius_scale(r->s->pm.beam_alpha, pass);
  wl_beam *pieces = malloc((bs->n ? bs->n : 1) * BEAM_MAX_PIECES * sizeof *pieces);
  wl_beam_tree t;
  memset(&t, 0, sizeof t);
  if (!pieces) return WL_ERR_NOMEM;
  size_t m = 0;
  double rsum = 0;
  for (size_t i = 0; i < bs->n; ++i) {
    wl_u32 bits;
    memcpy(&bits, &bs->list[i].power.s[3], sizeof bits);
    const wl_u32 med = bits & WL_BEAM_MEDIUM_MASK;
    if (med >= r->s->num_media) continue;
    cut_beam(&bs->list[i], &r->s->media[med], &bs->grid, s, pieces, &m, &rsum);
  }
  if ((err = wl_beam_tree_build(pieces, m, &t))) goto done;
  CL_CHECK(upload_tree(r, &t));
  r->st->beams += bs->n;
  r->st->beam_pieces = m;
  r->st->beam_radius_mean = m ? rsum / (double)m : 0;
fail:
done:
  wl_beam_tree_free(&t);
  free(pieces);
  r->st->beam_s += wl_now() - t0;
  return err;
}
