/* bench.h: the one table of wl_bench (tools/bench*.c).
 *
 * Every figure of the bench is one row: section, name, value, unit and a note (how it was
 * measured: "median of 5", the ratio to the baseline of the same run, what was left out).
 * A bench part calls bench_section() once, then bench_row() per figure; it never prints
 * figures itself. main() (tools/bench.c) prints all rows at the end as one aligned table
 * headed by the machine (CPU, cores, OpenCL device, PoCL version, date, load) and, with
 * --json, writes the same rows as one JSON document:
 *   {"machine": {...}, "args": "...", "rows": [{"section", "name", "value", "unit", "note"}]}
 * A value of NAN means "not measured": the table prints n/a, the JSON has null, and the note
 * says why. Rows keep the order they were added in; names are unique within a section.
 *
 * Timing rules (docs/performance.md): medians of >= 5 runs where a figure takes seconds or
 * less; a ratio row compares against a baseline measured in the same run. */
#ifndef WL_TOOLS_BENCH_H
#define WL_TOOLS_BENCH_H

#define BENCH_MAX_ROWS 512

/* Section of the rows added after this call (e.g. "bvh", "trace", "render", "ocean"). */
void bench_section(const char *section);

/* Adds one row to the current section; fmt (printf-style, may be NULL) is the note. */
void bench_row(const char *name, double value, const char *unit, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/* Value of an earlier row (section NULL: any section), NAN when there is none: for ratios. */
double bench_value(const char *section, const char *name);

/* Median of v[0..n-1] (sorts v in place); NAN when n is 0. */
double bench_median(double *v, int n);

#endif
