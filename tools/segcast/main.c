/*
 * main.c -- the segcast command: a table of subcommands.
 *
 * Exit status: 0 success, 1 failure (one line "segcast: WHAT: what is
 * wrong" on stderr), 2 usage error (unknown option, malformed number,
 * missing argument).
 */
#include "cli.h"

#include <stdio.h>
#include <string.h>

static const struct command {
    const char *name;
    int (*run)(int argc, char **argv);
    const char *summary;
} commands[] = {
    {"render", cmd_render, "render a volume (file, stdin or phantom) to an image"},
    {"info", cmd_info, "what a volume file holds; without FILE: the library"},
    {"phantom", cmd_phantom, "write a built-in phantom as a NRRD volume"},
    {"tf", cmd_tf, "list transfer function presets, or print one"},
    {"demo", cmd_demo, "render the default scene, with times and error"},
};
#define N_COMMANDS (sizeof commands / sizeof commands[0])

static void usage(FILE *f)
{
    fprintf(f, "usage: segcast COMMAND [OPTIONS] [ARGS]\n"
               "       segcast COMMAND --help | segcast --version\n\ncommands:\n");
    for (size_t i = 0; i < N_COMMANDS; i++)
        fprintf(f, "  %-8s %s\n", commands[i].name, commands[i].summary);
    fprintf(f, "\nSee segcast(1).\n");
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        usage(stderr);
        return CLI_EXIT_USAGE;
    }
    const char *name = argv[1];
    if (strcmp(name, "--help") == 0 || strcmp(name, "-h") == 0) {
        usage(stdout);
        return 0;
    }
    if (strcmp(name, "--version") == 0) {
        printf("segcast %s (library %s)\n", SEGCAST_VERSION_STRING, segcast_version());
        return 0;
    }
    if (strcmp(name, "help") == 0) {
        if (argc < 3) {
            usage(stdout);
            return 0;
        }
        /* "segcast help CMD" is "segcast CMD --help". */
        char help[] = "--help";
        char *args[3] = {argv[2], help, NULL};
        for (size_t i = 0; i < N_COMMANDS; i++)
            if (strcmp(commands[i].name, argv[2]) == 0)
                return commands[i].run(2, args);
        cli_error("help", "unknown command \"%s\" (see segcast --help)", argv[2]);
        return CLI_EXIT_USAGE;
    }
    for (size_t i = 0; i < N_COMMANDS; i++)
        if (strcmp(commands[i].name, name) == 0)
            return commands[i].run(argc - 1, argv + 1);
    cli_error(name, "unknown command (see segcast --help)");
    return CLI_EXIT_USAGE;
}
