/* scene_set.c: the "--set path=value" overrides, applied to the parsed JSON tree before it
 * is read, and the nesting limit (WL_SCENE_MAX_DEPTH) of the text and of the tree.
 *
 * Path syntax: key(.key | [N] | [name])*: [N] indexes an array ([length] appends), [name]
 * picks the array element whose "name" is name. Missing keys are created (an object, or an
 * array before [N]). The value is parsed as JSON, or taken as a string when it is not valid
 * JSON. Each override remembers the node it inserted, so that sc_fail can blame a bad value
 * on it; a later override that replaces the node makes the earlier one forget it.
 */
#include "scene_internal.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int sc_set_fail(sc_ctx *c, int idx, const char *fmt, ...) {
  char reason[400];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(reason, sizeof reason, fmt, ap);
  va_end(ap);
  if (c->err && c->errn) snprintf(c->err, c->errn, "--set %s: %s", c->set_text[idx], reason);
  return WL_ERR_SCENE;
}

/* Scans JSON text: deepest [ / { nesting (brackets inside strings ignored); optionally how many
 * brackets are still open at the end and whether it ends inside a string (truncated text). */
int sc_scan(const char *s, int *open, int *in_string) {
  int d = 0, maxd = 0, in_str = 0;
  for (; *s; ++s) {
    if (in_str) {
      if (*s == '\\' && s[1])
        ++s;
      else if (*s == '"')
        in_str = 0;
    } else if (*s == '"') {
      in_str = 1;
    } else if (*s == '[' || *s == '{') {
      if (++d > maxd) maxd = d;
    } else if ((*s == ']' || *s == '}') && d > 0) {
      --d;
    }
  }
  if (open) *open = d;
  if (in_string) *in_string = in_str;
  return maxd;
}

int sc_tree_depth(const cJSON *j, int limit) {
  if (!(cJSON_IsArray(j) || cJSON_IsObject(j))) return 0;
  int best = 0;
  if (limit <= 0) return 1;
  for (const cJSON *ch = j->child; ch && best < limit; ch = ch->next) {
    int d = sc_tree_depth(ch, limit - 1);
    if (d > best) best = d;
  }
  return best + 1;
}

typedef struct {
  int kind; /* 0 key, 1 index, 2 element by "name" */
  char text[WL_SCENE_NAME_MAX * 2];
  long index;
  size_t end; /* offset in the path just after this segment */
} sc_seg;

#define SC_MAX_SEGS WL_SCENE_MAX_DEPTH

static int sc_parse_set_path(sc_ctx *c, int idx, const char *path, size_t len, sc_seg *segs,
                             int *nseg) {
  size_t i = 0;
  int n = 0;
  while (i < len) {
    if (n == SC_MAX_SEGS) return sc_set_fail(c, idx, "path has more than %d parts", SC_MAX_SEGS);
    sc_seg *s = &segs[n];
    if (path[i] == '[') {
      if (n == 0) return sc_set_fail(c, idx, "bad path: it must start with a key");
      size_t j = i + 1;
      while (j < len && path[j] != ']') ++j;
      size_t k = j - i - 1;
      if (j == len || k == 0 || k >= sizeof s->text)
        return sc_set_fail(c, idx, "bad path: expected [N] or [name] after '%.*s'", (int)i, path);
      memcpy(s->text, path + i + 1, k);
      s->text[k] = '\0';
      s->kind = 2;
      if (strspn(s->text, "0123456789") == k) {
        s->kind = 1;
        s->index = k > 9 ? -1 : strtol(s->text, NULL, 10);
      }
      i = j + 1;
    } else {
      if (n > 0) {
        if (path[i] != '.')
          return sc_set_fail(c, idx, "bad path: expected '.' or '[' after '%.*s'", (int)i, path);
        ++i;
      }
      size_t j = i;
      while (j < len && path[j] != '.' && path[j] != '[' && path[j] != ']') ++j;
      size_t k = j - i;
      if (k == 0 || k >= sizeof s->text)
        return sc_set_fail(c, idx, "bad path: empty or overlong key after '%.*s'", (int)i, path);
      memcpy(s->text, path + i, k);
      s->text[k] = '\0';
      s->kind = 0;
      i = j;
    }
    s->end = i;
    ++n;
  }
  if (n == 0) return sc_set_fail(c, idx, "empty path (expected path=value)");
  *nseg = n;
  return 0;
}

/* Forgets earlier overrides whose node is about to be deleted with old. */
static void sc_forget_sets(sc_ctx *c, int idx, const cJSON *old) {
  for (int j = 0; j < idx; ++j)
    if (sc_contains(old, c->set_node[j])) c->set_node[j] = NULL;
}

/* Applies override idx ("a.b[2].c=value") to root and records the node it inserted. */
int sc_apply_set(sc_ctx *c, cJSON *root, int idx) {
  const char *text = c->set_text[idx];
  const char *eq = text ? strchr(text, '=') : NULL;
  if (!eq) return sc_set_fail(c, idx, "expected path=value");
  size_t plen = (size_t)(eq - text);
  const char *value = eq + 1;
  sc_seg segs[SC_MAX_SEGS];
  int nseg = 0;
  TRY(sc_parse_set_path(c, idx, text, plen, segs, &nseg));
  if (sc_scan(value, NULL, NULL) > WL_SCENE_MAX_DEPTH)
    return sc_set_fail(c, idx, "value nested deeper than %d levels", WL_SCENE_MAX_DEPTH);
  cJSON *val = cJSON_ParseWithOpts(value, NULL, 1);
  if (!val) val = cJSON_CreateString(value);
  if (!val) return sc_nomem(c);

  cJSON *cur = root, *created = NULL;
  cJSON_bool attached = 0;
  for (int si = 0; si < nseg; ++si) {
    const sc_seg *s = &segs[si];
    int last = si == nseg - 1;
    int here = (int)s->end; /* "x", "materials[water]": the path so far */
    cJSON *ch = NULL;
    if (s->kind == 0) {
      ch = cJSON_GetObjectItemCaseSensitive(cur, s->text);
      if (last) {
        if (ch) sc_forget_sets(c, idx, ch);
        attached = ch ? cJSON_ReplaceItemInObjectCaseSensitive(cur, s->text, val)
                      : cJSON_AddItemToObject(cur, s->text, val);
        break;
      }
      if (!ch) { /* create the missing container: an array before [N], else an object */
        if (segs[si + 1].kind == 2) {
          cJSON_Delete(val);
          return sc_set_fail(c, idx, "%.*s is not an array", here, text);
        }
        ch = segs[si + 1].kind == 1 ? cJSON_CreateArray() : cJSON_CreateObject();
        if (!ch || !cJSON_AddItemToObject(cur, s->text, ch)) {
          cJSON_Delete(ch);
          cJSON_Delete(val);
          return sc_nomem(c);
        }
        if (!created) created = ch;
      }
    } else {
      int size = cJSON_GetArraySize(cur);
      if (s->kind == 1) {
        ch = s->index >= 0 && s->index < size ? cJSON_GetArrayItem(cur, (int)s->index) : NULL;
      } else {
        for (cJSON *e = cur->child; e && !ch; e = e->next) {
          const cJSON *nm = cJSON_GetObjectItemCaseSensitive(e, "name");
          if (cJSON_IsString(nm) && !strcmp(nm->valuestring, s->text)) ch = e;
        }
      }
      if (last && !ch && s->kind == 1 && s->index == size) { /* [size] appends */
        attached = cJSON_AddItemToArray(cur, val);
        break;
      }
      if (!ch) {
        cJSON_Delete(val);
        if (s->kind == 1)
          return sc_set_fail(c, idx, "%.*s: index out of range (array length %d)", here, text, size);
        return sc_set_fail(c, idx, "%.*s: no element named '%s'", here, text, s->text);
      }
      if (last) {
        sc_forget_sets(c, idx, ch);
        attached = cJSON_ReplaceItemViaPointer(cur, ch, val);
        break;
      }
    }
    if (segs[si + 1].kind == 0 && !cJSON_IsObject(ch)) {
      cJSON_Delete(val);
      return sc_set_fail(c, idx, "%.*s is not an object", here, text);
    }
    if (segs[si + 1].kind != 0 && !cJSON_IsArray(ch)) {
      cJSON_Delete(val);
      return sc_set_fail(c, idx, "%.*s is not an array", here, text);
    }
    cur = ch;
  }
  if (!attached) { /* only an allocation failure inside cJSON gets here */
    cJSON_Delete(val);
    return sc_nomem(c);
  }
  c->set_node[idx] = created ? created : val;
  return 0;
}

