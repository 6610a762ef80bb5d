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

/* `waterlight ocean SCENE --frame F --export FILE...` (host/cli/ocean_cli.c). */
int wl_cmd_ocean(int argc, char **argv);

#endif
