/* scene_read.c: reading the scene's JSON tree, one typed field at a time.
 *
 * A JSON path (sc_path: "materials[2].albedo") names every value; a reader either stores
 * the value and returns 0, or writes one line "<file>: <path>: <reason>" (naming the range
 * or the type it expected and, for a number, what it got) and returns WL_ERR_SCENE.
 * A value that an override inserted is blamed on the override ("--set <text>: ...").
 * Field readers take a default: absent key -> default; a NULL default makes it required.
 */
#include "scene_internal.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

sc_path sc_root(void) {
  sc_path p;
  p.s[0] = '\0';
  return p;
}

sc_path sc_key(const sc_path *p, const char *key) {
  sc_path q;
  int k = snprintf(q.s, sizeof q.s, "%s%s%s", p->s, p->s[0] ? "." : "", key);
  if (k < 0 || (size_t)k >= sizeof q.s) memcpy(q.s + sizeof q.s - 4, "...", 4);
  return q;
}

sc_path sc_idx(const sc_path *p, size_t i) {
  sc_path q;
  int k = snprintf(q.s, sizeof q.s, "%s[%zu]", p->s, i);
  if (k < 0 || (size_t)k >= sizeof q.s) memcpy(q.s + sizeof q.s - 4, "...", 4);
  return q;
}

/* True when node is root or inside root's subtree. */
int sc_contains(const cJSON *root, const cJSON *node) {
  if (!root || !node) return 0;
  if (root == node) return 1;
  for (const cJSON *ch = root->child; ch; ch = ch->next)
    if (sc_contains(ch, node)) return 1;
  return 0;
}

/* Writes "<prefix>: <path>: <reason>" and returns WL_ERR_SCENE. node (may be NULL) is the JSON
 * value at fault; it picks the "--set ..." prefix when an override put it there. */
/* The one-line "<prefix>: <path>: <reason>" of sc_fail and sc_warn into buf. */
static void sc_vline(const sc_ctx *c, const cJSON *node, const sc_path *p, char *buf, size_t n,
                     const char *fmt, va_list ap) {
  char reason[512];
  vsnprintf(reason, sizeof reason, fmt, ap);
  const char *prefix = c->name, *set = NULL;
  for (int i = c->nsets - 1; i >= 0 && node; --i)
    if (sc_contains(c->set_node[i], node)) {
      set = c->set_text[i];
      break;
    }
  if (!buf || !n) return;
  if (set)
    snprintf(buf, n, "--set %s: %s%s%s", set, p ? p->s : "", p && p->s[0] ? ": " : "", reason);
  else
    snprintf(buf, n, "%s: %s%s%s", prefix, p ? p->s : "", p && p->s[0] ? ": " : "", reason);
}

int sc_fail(sc_ctx *c, const cJSON *node, const sc_path *p, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  sc_vline(c, node, p, c->err, c->errn, fmt, ap);
  va_end(ap);
  return WL_ERR_SCENE;
}

int sc_warn(sc_ctx *c, const cJSON *node, const sc_path *p, const char *fmt, ...) {
  char line[1024];
  va_list ap;
  va_start(ap, fmt);
  sc_vline(c, node, p, line, sizeof line, fmt, ap);
  va_end(ap);
  if (c->strict) {
    if (c->err && c->errn) snprintf(c->err, c->errn, "%s (an error with --strict)", line);
    return WL_ERR_SCENE;
  }
  size_t l = strlen(line);
  char *w = realloc(c->warn, c->warn_len + l + 2);
  if (!w) return sc_nomem(c);
  c->warn = w;
  memcpy(w + c->warn_len, line, l);
  w[c->warn_len + l] = '\n';
  w[c->warn_len + l + 1] = 0;
  c->warn_len += l + 1;
  c->nwarn++;
  return 0;
}

int sc_nomem(sc_ctx *c) {
  if (c->err && c->errn) snprintf(c->err, c->errn, "%s: out of memory", c->name);
  return WL_ERR_NOMEM;
}


static int sc_in(double v, sc_range r) {
  if (!isfinite(v)) return 0;
  if (r.lo_open ? !(v > r.lo) : !(v >= r.lo)) return 0;
  if (r.hi_open ? !(v < r.hi) : !(v <= r.hi)) return 0;
  return 1;
}

static void sc_fmt_num(char *buf, size_t n, double v) {
  if (isfinite(v) && v == floor(v) && fabs(v) < 1e15)
    snprintf(buf, n, "%.0f", v);
  else
    snprintf(buf, n, "%g", v);
}

static void sc_fmt_range(char *buf, size_t n, sc_range r) {
  char lo[32], hi[32];
  sc_fmt_num(lo, sizeof lo, r.lo);
  sc_fmt_num(hi, sizeof hi, r.hi);
  snprintf(buf, n, "%c%s,%s%c", r.lo_open ? '(' : '[', lo, hi, r.hi_open ? ')' : ']');
}

/* ", got 1e+999"-style suffix for a wrong number; "" for other JSON types. */
static void sc_fmt_got(char *buf, size_t n, const cJSON *item) {
  buf[0] = '\0';
  if (cJSON_IsNumber(item)) {
    char v[32];
    sc_fmt_num(v, sizeof v, item->valuedouble);
    snprintf(buf, n, ", got %s", v);
  }
}

const cJSON *sc_get(const cJSON *obj, const char *key) {
  return cJSON_GetObjectItemCaseSensitive(obj, key);
}

int sc_missing(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key,
               const char *what) {
  sc_path q = sc_key(p, key);
  return sc_fail(c, obj, &q, "missing (expected %s)", what);
}

/* names (NULL-terminated) joined by ", ", each in double quotes when quoted; as many whole
 * names as fit in buf. */
static void sc_join(char *buf, size_t n, const char *const *names, int quoted) {
  size_t len = 0;
  buf[0] = '\0';
  for (const char *const *a = names; *a; ++a) {
    const char *sep = a == names ? "" : ", ";
    int k = quoted ? snprintf(buf + len, n - len, "%s\"%s\"", sep, *a)
                   : snprintf(buf + len, n - len, "%s%s", sep, *a);
    if (k < 0 || (size_t)k >= n - len) break;
    len += (size_t)k;
  }
}

/* obj must be an object whose keys are all in allowed (NULL-terminated), each at most once. */
int sc_keys(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *const *allowed) {
  if (!cJSON_IsObject(obj)) return sc_fail(c, obj, p, "expected an object");
  for (const cJSON *ch = obj->child; ch; ch = ch->next) {
    int known = 0;
    for (const char *const *a = allowed; *a && !known; ++a) known = !strcmp(*a, ch->string);
    sc_path q = sc_key(p, ch->string);
    if (!known) {
      char list[400];
      sc_join(list, sizeof list, allowed, 0);
      return sc_fail(c, ch, &q, "unknown key (expected one of: %s)", list);
    }
    for (const cJSON *prev = obj->child; prev != ch; prev = prev->next)
      if (!strcmp(prev->string, ch->string)) return sc_fail(c, ch, &q, "duplicate key");
  }
  return 0;
}

/* One number in r. */
int sc_number(sc_ctx *c, const cJSON *item, const sc_path *p, sc_range r, double *out) {
  if (cJSON_IsNumber(item) && sc_in(item->valuedouble, r)) {
    *out = item->valuedouble;
    return 0;
  }
  char rs[80], got[48];
  sc_fmt_range(rs, sizeof rs, r);
  sc_fmt_got(got, sizeof got, item);
  return sc_fail(c, item, p, "expected a number in %s%s", rs, got);
}

/* n numbers in r as an array, or (scalar_ok) one number used for all n. */
int sc_numbers(sc_ctx *c, const cJSON *item, const sc_path *p, int n, sc_range r,
               int scalar_ok, double *out) {
  int ok = 0;
  if (scalar_ok && cJSON_IsNumber(item)) {
    ok = sc_in(item->valuedouble, r);
    for (int i = 0; ok && i < n; ++i) out[i] = item->valuedouble;
  } else if (cJSON_IsArray(item)) {
    int i = 0;
    ok = 1;
    for (const cJSON *e = item->child; e && ok; e = e->next, ++i) {
      ok = i < n && cJSON_IsNumber(e) && sc_in(e->valuedouble, r);
      if (ok) out[i] = e->valuedouble;
    }
    ok = ok && i == n;
  }
  if (ok) return 0;
  char rs[80];
  sc_fmt_range(rs, sizeof rs, r);
  if (scalar_ok) return sc_fail(c, item, p, "expected a number or %d numbers in %s", n, rs);
  return sc_fail(c, item, p, "expected %d numbers in %s", n, rs);
}

/* An integer in [lo, hi]. */
int sc_integer(sc_ctx *c, const cJSON *item, const sc_path *p, double lo, double hi,
               int64_t *out) {
  if (cJSON_IsNumber(item)) {
    double v = item->valuedouble;
    if (isfinite(v) && v == floor(v) && v >= lo && v <= hi) {
      *out = (int64_t)v;
      return 0;
    }
  }
  char a[32], b[32], got[48];
  sc_fmt_num(a, sizeof a, lo);
  sc_fmt_num(b, sizeof b, hi);
  sc_fmt_got(got, sizeof got, item);
  return sc_fail(c, item, p, "expected an integer in [%s,%s]%s", a, b, got);
}

/* Field readers: def == NULL makes the key required. */
int sc_field_num(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key,
                 sc_range r, const double *def, double *out) {
  const cJSON *it = sc_get(obj, key);
  if (!it) {
    if (def) {
      *out = *def;
      return 0;
    }
    char rs[80], what[100];
    sc_fmt_range(rs, sizeof rs, r);
    snprintf(what, sizeof what, "a number in %s", rs);
    return sc_missing(c, obj, p, key, what);
  }
  sc_path q = sc_key(p, key);
  return sc_number(c, it, &q, r, out);
}

int sc_field_vec(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key, int n,
                 sc_range r, int scalar_ok, const double *def, double *out) {
  const cJSON *it = sc_get(obj, key);
  if (!it) {
    if (def) {
      memcpy(out, def, (size_t)n * sizeof *out);
      return 0;
    }
    char rs[80], what[120];
    sc_fmt_range(rs, sizeof rs, r);
    snprintf(what, sizeof what, "%s%d numbers in %s", scalar_ok ? "a number or " : "", n, rs);
    return sc_missing(c, obj, p, key, what);
  }
  sc_path q = sc_key(p, key);
  return sc_numbers(c, it, &q, n, r, scalar_ok, out);
}

int sc_field_int(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key,
                 double lo, double hi, const int64_t *def, int64_t *out) {
  const cJSON *it = sc_get(obj, key);
  if (!it) {
    if (def) {
      *out = *def;
      return 0;
    }
    char a[32], b[32], what[100];
    sc_fmt_num(a, sizeof a, lo);
    sc_fmt_num(b, sizeof b, hi);
    snprintf(what, sizeof what, "an integer in [%s,%s]", a, b);
    return sc_missing(c, obj, p, key, what);
  }
  sc_path q = sc_key(p, key);
  return sc_integer(c, it, &q, lo, hi, out);
}

int sc_field_bool(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key,
                  int def, int *out) {
  const cJSON *it = sc_get(obj, key);
  if (!it) {
    *out = def;
    return 0;
  }
  if (!cJSON_IsBool(it)) {
    sc_path q = sc_key(p, key);
    return sc_fail(c, it, &q, "expected true or false");
  }
  *out = cJSON_IsTrue(it);
  return 0;
}

/* A string of min_len..max_len bytes; absent: *out = def (NULL def: required). */
int sc_field_str(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key,
                 size_t min_len, size_t max_len, const char *def, const char **out) {
  const cJSON *it = sc_get(obj, key);
  char what[80];
  if (min_len)
    snprintf(what, sizeof what, "a string of %zu to %zu characters", min_len, max_len);
  else
    snprintf(what, sizeof what, "a string of at most %zu characters", max_len);
  if (!it) {
    if (def) {
      *out = def;
      return 0;
    }
    return sc_missing(c, obj, p, key, what);
  }
  size_t len = cJSON_IsString(it) ? strlen(it->valuestring) : 0;
  if (!cJSON_IsString(it) || len < min_len || len > max_len) {
    sc_path q = sc_key(p, key);
    return sc_fail(c, it, &q, "expected %s", what);
  }
  *out = it->valuestring;
  return 0;
}

/* One of names (NULL-terminated); *out = its index. def < 0: required. */
int sc_field_enum(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key,
                  const char *const *names, int def, int *out) {
  const cJSON *it = sc_get(obj, key);
  char list[200];
  sc_join(list, sizeof list, names, 1);
  if (!it) {
    if (def >= 0) {
      *out = def;
      return 0;
    }
    char what[220];
    snprintf(what, sizeof what, "one of %s", list);
    return sc_missing(c, obj, p, key, what);
  }
  if (cJSON_IsString(it))
    for (int i = 0; names[i]; ++i)
      if (!strcmp(names[i], it->valuestring)) {
        *out = i;
        return 0;
      }
  sc_path q = sc_key(p, key);
  return sc_fail(c, it, &q, "expected one of %s", list);
}

