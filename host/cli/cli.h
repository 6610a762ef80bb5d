/* cli.h: the waterlight command's subcommands that live outside main.c. Only the waterlight
 * binary links host/cli/; the library (the .c files directly in host/) never declares or
 * calls a command.
 *
 * Rules: a command takes the arguments after its name, prints its own messages (stderr;
 * --help to stdout) and returns the process exit code: 0 done, 2 bad input (arguments,
 * scene), 1 runtime failure.
 */
#ifndef WL_CLI_H
#define WL_CLI_H
#include <stdio.h>

#include "cl_util.h"
#include "pathtrace.h"
#include "scene.h"

/* `waterlight ocean SCENE --frame F --export FILE...` (host/cli/ocean_cli.c). */
int wl_cmd_ocean(int argc, char **argv);

/* A render's statistics (host/cli/stats_out.c): the --stats-json document (malloc'd text,
 * the caller frees it; NULL when out of memory), and the stats block printed to f. total_s:
 * the whole process's seconds so far; partial: the render was stopped early. */
char *wl_cli_stats_json(const wl_scene *s, const wl_render_stats *st, const wl_cl *cl,
                        double total_s, int partial);
void wl_cli_print_stats(FILE *f, const wl_scene *s, const wl_render_stats *st, const wl_cl *cl,
                        double total_s);

#endif
