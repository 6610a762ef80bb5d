// image_oiio.cpp: the image.h contract on top of OpenImageIO 2.4. The only C++ file in the
// project. Rules: every entry point is extern "C" and catches everything (no exception
// escapes into C); every failure is reported as one line "<path>: <reason>" in err; the
// temporary file of a write is removed on every failure path (TempFile's destructor), so
// an existing target is never touched unless the rename succeeds.

#include "image.h"

#include <OpenImageIO/imageio.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <memory>
#include <string>
#include <vector>

namespace {

// Writes "<path>: <reason>" into err as one line (newlines and tabs become spaces, runs of
// whitespace collapse) and returns -1.
int wl_fail(char *err, size_t errn, const std::string &path, const std::string &reason) {
  if (!err || errn == 0) return -1;
  std::string msg = (path.empty() ? std::string("(no path)") : path) + ": " + reason;
  std::string line;
  line.reserve(msg.size());
  bool space = false;
  for (char c : msg) {
    if (c == '\n' || c == '\r' || c == '\t' || c == ' ') {
      space = true;
      continue;
    }
    if (space && !line.empty()) line += ' ';
    space = false;
    line += c;
  }
  while (!line.empty() && (line.back() == ':' || line.back() == ' ')) line.pop_back();
  std::snprintf(err, errn, "%s", line.c_str());
  return -1;
}

// Last-resort report for the catch blocks: no allocation, so nothing can throw here.
int fail_c(char *err, size_t errn, const char *path, const char *what, const char *detail) {
  if (err && errn > 0)
    std::snprintf(err, errn, "%s: %s%s", path && *path ? path : "(no path)", what, detail);
  return -1;
}

// OIIO reports errors about the temporary file; name the target instead.
std::string replace_all(std::string s, const std::string &from, const std::string &to) {
  if (from.empty()) return s;
  for (size_t pos = s.find(from); pos != std::string::npos; pos = s.find(from, pos + to.size()))
    s.replace(pos, from.size(), to);
  return s;
}

std::string or_unknown(const std::string &s) { return s.empty() ? "unknown OpenImageIO error" : s; }

enum class Format { unsupported, exr, png, ppm };

struct PathParts {
  std::string dir;  // "" when the path has no directory part
  std::string stem; // file name without the extension
  std::string ext;  // extension as written, without the dot ("" if none)
};

PathParts split_path(const std::string &path) {
  PathParts p;
  size_t slash = path.find_last_of('/');
  std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
  if (slash != std::string::npos) p.dir = slash == 0 ? "/" : path.substr(0, slash);
  size_t dot = name.find_last_of('.');
  if (dot == std::string::npos || dot == 0) {
    p.stem = name;
  } else {
    p.stem = name.substr(0, dot);
    p.ext = name.substr(dot + 1);
  }
  return p;
}

Format format_of(const std::string &ext) {
  std::string e;
  for (char c : ext) e += (char)((c >= 'A' && c <= 'Z') ? c - 'A' + 'a' : c);
  if (e == "exr") return Format::exr;
  if (e == "png") return Format::png;
  if (e == "ppm") return Format::ppm;
  return Format::unsupported;
}

// IEC 61966-2-1 sRGB encoding of a linear value already clamped to [0, 1].
double srgb_encode(double v) {
  return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
}

// 8-bit sRGB code of a linear colour value scaled by `scale`; NaN/Inf give 0.
unsigned char srgb_code(float v, double scale) {
  double x = (double)v * scale;
  if (!std::isfinite(x) || !(x > 0.0)) return 0;
  if (x >= 1.0) return 255;
  return (unsigned char)std::floor(srgb_encode(x) * 255.0 + 0.5);
}

// 8-bit code of a linear alpha value; NaN/Inf give 0.
unsigned char alpha_code(float a) {
  if (!std::isfinite(a) || !(a > 0.0f)) return 0;
  if (a >= 1.0f) return 255;
  return (unsigned char)std::floor((double)a * 255.0 + 0.5);
}

// The temporary output file: removed by the destructor unless commit() renamed it.
struct TempFile {
  std::string path;
  bool live = false;
  ~TempFile() {
    if (live) std::remove(path.c_str());
  }
};

std::atomic<unsigned> g_temp_seq{0};

// fsync()s path (a file, or a directory so that a rename in it is durable); errno on failure.
int sync_path(const std::string &path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return errno;
  const int rc = ::fsync(fd) == 0 ? 0 : errno;
  ::close(fd);
  return rc == EINVAL ? 0 : rc; // some file systems cannot sync a directory: not an error
}

// names: EXR channel names (any ch >= 1; EXR only) or null (ch 3 or 4, R G B [A]); sync: the
// file is fsync'd before the rename and its directory after, so the new file survives a crash
// of the machine too (checkpoints).
int write_impl(const char *cpath, int w, int h, int ch, const float *px,
               const wl_image_attr *attrs, int nattrs, float exposure_stops, char *err,
               size_t errn, const char *const *names = nullptr, bool sync = false) {
  if (!cpath || !*cpath) return wl_fail(err, errn, "", "no output path given");
  const std::string path(cpath);
  PathParts parts = split_path(path);
  Format fmt = format_of(parts.ext);
  if (fmt == Format::unsupported)
    return wl_fail(err, errn, path, "unsupported output format (use .exr, .png or .ppm)");
  if (w <= 0 || h <= 0)
    return wl_fail(err, errn, path,
                   "invalid image size " + std::to_string(w) + "x" + std::to_string(h));
  if (names && fmt != Format::exr)
    return wl_fail(err, errn, path, "named channels need an .exr file");
  if (names ? ch < 1 || ch > 1024 : ch != 3 && ch != 4)
    return wl_fail(err, errn, path,
                   "unsupported channel count " + std::to_string(ch) +
                   (names ? " (need 1 to 1024)" : " (need 3 or 4)"));
  for (int c = 0; names && c < ch; ++c)
    if (!names[c] || !*names[c])
      return wl_fail(err, errn, path, "channel " + std::to_string(c) + " has no name");
  if ((uint64_t)w * (uint64_t)h > (uint64_t)SIZE_MAX / (4u * (uint64_t)ch))
    return wl_fail(err, errn, path, "image too large");
  if (!px) return wl_fail(err, errn, path, "no pixel data");
  if (nattrs < 0 || (nattrs > 0 && !attrs))
    return wl_fail(err, errn, path, "invalid attribute list");
  for (int i = 0; i < nattrs; ++i)
    if (!attrs[i].key || !*attrs[i].key || !attrs[i].value)
      return wl_fail(err, errn, path, "attribute " + std::to_string(i) + " has no key or value");

  const std::string dir = parts.dir.empty() ? "." : parts.dir;
  struct stat st;
  if (stat(dir.c_str(), &st) != 0) {
    const int e = errno;
    return wl_fail(err, errn, path, "directory '" + dir + "' " +
                   (e == ENOENT ? std::string("does not exist") : std::strerror(e)));
  }
  if (!S_ISDIR(st.st_mode)) return wl_fail(err, errn, path, "'" + dir + "' is not a directory");
  // A target that is a directory is caught by rename() (EISDIR), which also exercises the
  // cleanup of the temporary file.

  const size_t npix = (size_t)w * (size_t)h;
  const int out_ch = fmt == Format::ppm ? 3 : ch;
  std::vector<unsigned char> codes;
  if (fmt != Format::exr) {
    const double scale = std::exp2((double)exposure_stops);
    codes.resize(npix * (size_t)out_ch);
    for (size_t i = 0; i < npix; ++i) {
      const float *s = px + i * (size_t)ch;
      unsigned char *d = codes.data() + i * (size_t)out_ch;
      for (int c = 0; c < 3; ++c) d[c] = srgb_code(s[c], scale);
      if (out_ch == 4) d[3] = alpha_code(s[3]);
    }
  }

  const char *plugin = fmt == Format::exr ? "openexr" : fmt == Format::png ? "png" : "pnm";
  OIIO::ImageSpec spec(w, h, out_ch, fmt == Format::exr ? OIIO::TypeDesc::FLOAT
                                                        : OIIO::TypeDesc::UINT8);
  if (fmt == Format::exr) {
    spec.attribute("oiio:ColorSpace", "Linear");
    spec.attribute("compression", "zip"); // lossless: every float bit comes back
    if (names) {
      spec.channelnames.clear();
      for (int c = 0; c < ch; ++c) spec.channelnames.emplace_back(names[c]);
      spec.alpha_channel = -1;
    }
  } else if (fmt == Format::png) {
    spec.attribute("oiio:ColorSpace", "sRGB");
    if (out_ch == 4) spec.attribute("oiio:UnassociatedAlpha", 1); // write our codes verbatim
  } else {
    spec.attribute("pnm:binary", 1); // P6
  }
  if (fmt != Format::ppm)
    for (int i = 0; i < nattrs; ++i) spec.attribute(attrs[i].key, attrs[i].value);

  TempFile tmp;
  tmp.path = (parts.dir.empty() ? std::string() : parts.dir + "/") + "." + parts.stem + ".tmp" +
             std::to_string((long)getpid()) + "-" + std::to_string(g_temp_seq++) + "." +
             parts.ext;

  auto out = OIIO::ImageOutput::create(plugin);
  if (!out) return wl_fail(err, errn, path, "no OpenImageIO writer for '" +
                           std::string(plugin) + "': " + or_unknown(OIIO::geterror()));
  tmp.live = true; // from here on the file may exist
  auto oiio_fail = [&](const std::string &what) {
    std::string msg = replace_all(or_unknown(out->geterror()), tmp.path, path);
    out.reset();
    return wl_fail(err, errn, path, what + ": " + msg);
  };
  if (!out->open(tmp.path, spec)) return oiio_fail("cannot open for writing");
  bool ok = fmt == Format::exr ? out->write_image(OIIO::TypeDesc::FLOAT, px)
                               : out->write_image(OIIO::TypeDesc::UINT8, codes.data());
  if (!ok) {
    std::string msg = replace_all(or_unknown(out->geterror()), tmp.path, path);
    out->close();
    out.reset();
    return wl_fail(err, errn, path, "write failed: " + msg);
  }
  if (!out->close()) return oiio_fail("write failed");
  out.reset();
  if (sync) {
    if (int e = sync_path(tmp.path))
      return wl_fail(err, errn, path, "cannot sync the temporary file: " +
                     std::string(std::strerror(e)));
  }
  if (std::rename(tmp.path.c_str(), path.c_str()) != 0) {
    int e = errno;
    return wl_fail(err, errn, path, "cannot rename temporary file: " + std::string(std::strerror(e)));
  }
  tmp.live = false;
  if (sync) {
    if (int e = sync_path(parts.dir.empty() ? "." : parts.dir))
      return wl_fail(err, errn, path, "written, but its directory cannot be synced: " +
                     std::string(std::strerror(e)));
  }
  return 0;
}

// Opens path for reading with alpha left as stored; on failure fills err and returns null.
std::unique_ptr<OIIO::ImageInput> open_input(const char *path, char *err, size_t errn) {
  struct stat st;
  if (stat(path, &st) != 0) {
    int e = errno;
    wl_fail(err, errn, path, "cannot open: " + std::string(std::strerror(e)));
    return nullptr;
  }
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);
  auto in = OIIO::ImageInput::open(path, &config);
  if (!in) wl_fail(err, errn, path, or_unknown(OIIO::geterror()));
  return in;
}

int read_impl(const char *path, int *w, int *h, int *ch, float **px, char *err, size_t errn) {
  if (px) *px = nullptr;
  if (!path || !*path) return wl_fail(err, errn, "", "no input path given");
  if (!w || !h || !ch || !px) return wl_fail(err, errn, path, "null output argument");
  auto in = open_input(path, err, errn);
  if (!in) return -1;
  const OIIO::ImageSpec &spec = in->spec();
  if (spec.deep) return wl_fail(err, errn, path, "deep images are not supported");
  if (spec.width <= 0 || spec.height <= 0 || spec.depth != 1 || spec.nchannels <= 0)
    return wl_fail(err, errn, path, "unsupported image shape " + std::to_string(spec.width) +
                   "x" + std::to_string(spec.height) + "x" + std::to_string(spec.depth) +
                   ", " + std::to_string(spec.nchannels) + " channels");
  const uint64_t count = (uint64_t)spec.width * (uint64_t)spec.height * (uint64_t)spec.nchannels;
  if (count > (uint64_t)SIZE_MAX / sizeof(float)) return wl_fail(err, errn, path, "image too large");
  std::unique_ptr<float, void (*)(void *)> data(
      (float *)std::malloc((size_t)count * sizeof(float)), std::free);
  if (!data) return wl_fail(err, errn, path, "out of memory");
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, data.get()))
    return wl_fail(err, errn, path, "read failed: " + or_unknown(in->geterror()));
  *w = spec.width;
  *h = spec.height;
  *ch = spec.nchannels;
  in->close();
  *px = data.release();
  return 0;
}

int read_channels_impl(const char *path, int w, int h, int nch, const char *const *names,
                       float *px, char *err, size_t errn) {
  if (!path || !*path) return wl_fail(err, errn, "", "no input path given");
  if (w <= 0 || h <= 0 || nch <= 0 || !names || !px)
    return wl_fail(err, errn, path, "invalid channel request");
  auto in = open_input(path, err, errn);
  if (!in) return -1;
  const OIIO::ImageSpec &spec = in->spec();
  if (spec.deep || spec.depth != 1 || spec.width != w || spec.height != h)
    return wl_fail(err, errn, path, "is " + std::to_string(spec.width) + "x" +
                   std::to_string(spec.height) + ", expected " + std::to_string(w) + "x" +
                   std::to_string(h));
  std::vector<int> idx((size_t)nch);
  for (int c = 0; c < nch; ++c) {
    idx[(size_t)c] = spec.channelindex(names[c] ? names[c] : "");
    if (idx[(size_t)c] < 0)
      return wl_fail(err, errn, path, "no channel '" + std::string(names[c] ? names[c] : "") +
                     "'");
  }
  const size_t npix = (size_t)w * (size_t)h, all = (size_t)spec.nchannels;
  if (npix > SIZE_MAX / sizeof(float) / all) return wl_fail(err, errn, path, "image too large");
  std::vector<float> buf(npix * all);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, buf.data()))
    return wl_fail(err, errn, path, "read failed: " + or_unknown(in->geterror()));
  in->close();
  for (size_t i = 0; i < npix; ++i)
    for (int c = 0; c < nch; ++c) px[i * (size_t)nch + (size_t)c] = buf[i * all + (size_t)idx[(size_t)c]];
  return 0;
}

int read_attr_impl(const char *path, const char *key, char *value, size_t n, char *err,
                   size_t errn) {
  if (!path || !*path) return wl_fail(err, errn, "", "no input path given");
  if (!key || !*key) return wl_fail(err, errn, path, "no attribute key given");
  if (!value || n == 0) return wl_fail(err, errn, path, "no room for the attribute value");
  value[0] = '\0';
  auto in = open_input(path, err, errn);
  if (!in) return -1;
  const OIIO::ParamValue *p = in->spec().find_attribute(key);
  if (!p) return wl_fail(err, errn, path, "no attribute '" + std::string(key) + "'");
  std::string s = p->type() == OIIO::TypeString ? p->get_ustring().string()
                                                : p->get_string(1 << 16);
  if (s.size() + 1 > n)
    return wl_fail(err, errn, path, "attribute '" + std::string(key) + "' is " +
                   std::to_string(s.size()) + " bytes, longer than the buffer");
  std::memcpy(value, s.c_str(), s.size() + 1);
  return 0;
}

// wl_image_read_rgba: see image.h.
int read_rgba_impl(const char *path, size_t max_pixels, int *w, int *h, float **px, int *is_srgb,
                   char *err, size_t errn) {
  if (px) *px = nullptr;
  if (!path || !*path) return wl_fail(err, errn, "", "no input path given");
  if (!w || !h || !px) return wl_fail(err, errn, path, "null output argument");
  auto in = open_input(path, err, errn);
  if (!in) return -1;
  const OIIO::ImageSpec &spec = in->spec();
  if (spec.deep) return wl_fail(err, errn, path, "deep images are not supported");
  if (spec.width <= 0 || spec.height <= 0 || spec.depth != 1 || spec.nchannels <= 0)
    return wl_fail(err, errn, path, "unsupported image shape " + std::to_string(spec.width) +
                   "x" + std::to_string(spec.height) + "x" + std::to_string(spec.depth) +
                   ", " + std::to_string(spec.nchannels) + " channels");
  const uint64_t npix = (uint64_t)spec.width * (uint64_t)spec.height;
  if (max_pixels > 0 && npix > (uint64_t)max_pixels)
    return wl_fail(err, errn, path, "image is " + std::to_string(spec.width) + "x" +
                   std::to_string(spec.height) + " (" + std::to_string(npix) +
                   " pixels), more than the limit of " + std::to_string(max_pixels));
  const int nch = spec.nchannels < 4 ? spec.nchannels : 4;
  if (npix > (uint64_t)SIZE_MAX / (4 * sizeof(float)))
    return wl_fail(err, errn, path, "image too large");
  std::vector<float> src((size_t)npix * (size_t)nch);
  if (!in->read_image(0, 0, 0, nch, OIIO::TypeDesc::FLOAT, src.data()))
    return wl_fail(err, errn, path, "read failed: " + or_unknown(in->geterror()));
  std::unique_ptr<float, void (*)(void *)> data(
      (float *)std::malloc((size_t)npix * 4 * sizeof(float)), std::free);
  if (!data) return wl_fail(err, errn, path, "out of memory");
  float *d = data.get();
  for (size_t i = 0; i < (size_t)npix; ++i) {
    const float *s = src.data() + i * (size_t)nch;
    float *o = d + 4 * i;
    if (nch <= 2) {
      o[0] = o[1] = o[2] = s[0];
      o[3] = nch == 2 ? s[1] : 1.0f;
    } else {
      o[0] = s[0];
      o[1] = s[1];
      o[2] = s[2];
      o[3] = nch == 4 ? s[3] : 1.0f;
    }
  }
  if (is_srgb) {
    const OIIO::TypeDesc f = spec.format;
    const bool integer = f.basetype != OIIO::TypeDesc::FLOAT &&
                         f.basetype != OIIO::TypeDesc::HALF &&
                         f.basetype != OIIO::TypeDesc::DOUBLE;
    std::string cs = spec.get_string_attribute("oiio:ColorSpace");
    for (auto &c : cs) c = (char)((c >= 'A' && c <= 'Z') ? c - 'A' + 'a' : c);
    const bool linear = cs == "linear" || cs == "scene_linear" || cs == "lin_srgb" ||
                        cs == "raw";
    *is_srgb = integer && !linear ? 1 : 0;
  }
  *w = spec.width;
  *h = spec.height;
  in->close();
  *px = data.release();
  return 0;
}

} // namespace

extern "C" int wl_image_write(const char *path, int w, int h, int ch, const float *px,
                              const wl_image_attr *attrs, int nattrs, float exposure_stops,
                              char *err, size_t errn) {
  try {
    return write_impl(path, w, h, ch, px, attrs, nattrs, exposure_stops, err, errn);
  } catch (const std::exception &e) {
    return fail_c(err, errn, path, "C++ exception: ", e.what());
  } catch (...) {
    return fail_c(err, errn, path, "unexpected C++ exception", "");
  }
}

extern "C" int wl_image_write_channels(const char *path, int w, int h, int ch,
                                       const char *const *names, const float *px,
                                       const wl_image_attr *attrs, int nattrs, int sync,
                                       char *err, size_t errn) {
  try {
    if (!names) return fail_c(err, errn, path, "no channel names given", "");
    return write_impl(path, w, h, ch, px, attrs, nattrs, 0.0f, err, errn, names, sync != 0);
  } catch (const std::exception &e) {
    return fail_c(err, errn, path, "C++ exception: ", e.what());
  } catch (...) {
    return fail_c(err, errn, path, "unexpected C++ exception", "");
  }
}

extern "C" int wl_image_read_channels(const char *path, int w, int h, int nch,
                                      const char *const *names, float *px, char *err,
                                      size_t errn) {
  try {
    return read_channels_impl(path, w, h, nch, names, px, err, errn);
  } catch (const std::exception &e) {
    return fail_c(err, errn, path, "C++ exception: ", e.what());
  } catch (...) {
    return fail_c(err, errn, path, "unexpected C++ exception", "");
  }
}

extern "C" int wl_image_read(const char *path, int *w, int *h, int *ch, float **px, char *err,
                             size_t errn) {
  try {
    return read_impl(path, w, h, ch, px, err, errn);
  } catch (const std::exception &e) {
    return fail_c(err, errn, path, "C++ exception: ", e.what());
  } catch (...) {
    return fail_c(err, errn, path, "unexpected C++ exception", "");
  }
}

extern "C" int wl_image_read_attr(const char *path, const char *key, char *value, size_t n,
                                  char *err, size_t errn) {
  try {
    return read_attr_impl(path, key, value, n, err, errn);
  } catch (const std::exception &e) {
    return fail_c(err, errn, path, "C++ exception: ", e.what());
  } catch (...) {
    return fail_c(err, errn, path, "unexpected C++ exception", "");
  }
}

extern "C" int wl_image_read_rgba(const char *path, size_t max_pixels, int *w, int *h,
                                  float **px, int *is_srgb, char *err, size_t errn) {
  try {
    return read_rgba_impl(path, max_pixels, w, h, px, is_srgb, err, errn);
  } catch (const std::exception &e) {
    return fail_c(err, errn, path, "C++ exception: ", e.what());
  } catch (...) {
    return fail_c(err, errn, path, "unexpected C++ exception", "");
  }
}
