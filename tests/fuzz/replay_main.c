/* SPDX-License-Identifier: MIT */
/* Corpus replay without libFuzzer: runs LLVMFuzzerTestOneInput over every
 * file of the given directories (or files), in name order. A directory
 * prefixed with '?' is optional (skipped when missing). Fails when nothing
 * was replayed; a violated invariant aborts (non-zero exit, CTest failure). */
#define _POSIX_C_SOURCE 200809L
#include "fuzz_common.h"

#include <dirent.h>
#include <sys/stat.h>

static size_t g_runs;

static int cmp_names(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static int run_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        fprintf(stderr, "replay: cannot open %s\n", path);
        return 1;
    }
    uint8_t *buf = malloc(FZ_MAX_INPUT + 1u);
    if (buf == NULL) {
        fclose(f);
        return 1;
    }
    size_t n = fread(buf, 1, FZ_MAX_INPUT + 1u, f);
    fclose(f);
    if (n > FZ_MAX_INPUT) {
        fprintf(stderr, "replay: %s longer than %u bytes, skipped\n", path, FZ_MAX_INPUT);
        free(buf);
        return 0;
    }
    /* Exactly n bytes of heap so that ASan sees reads past the input. */
    uint8_t *in = malloc(n > 0u ? n : 1u);
    if (in == NULL) {
        free(buf);
        return 1;
    }
    memcpy(in, buf, n);
    free(buf);
    if (getenv("SB_REPLAY_VERBOSE") != NULL) {
        fprintf(stderr, "replay: %s (%zu bytes)\n", path, n);
    }
    (void)LLVMFuzzerTestOneInput(in, n);
    free(in);
    g_runs++;
    return 0;
}

static int run_dir(const char *dir)
{
    DIR *d = opendir(dir);
    if (d == NULL) {
        fprintf(stderr, "replay: cannot open directory %s\n", dir);
        return 1;
    }
    char **names = NULL;
    size_t count = 0;
    size_t cap = 0;
    const struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (e->d_name[0] == '.') {
            continue;
        }
        if (count == cap) {
            cap = cap ? cap * 2u : 64u;
            char **grown = realloc(names, cap * sizeof(*names));
            if (grown == NULL) {
                closedir(d);
                return 1;
            }
            names = grown;
        }
        size_t len = strlen(dir) + strlen(e->d_name) + 2u;
        names[count] = malloc(len);
        if (names[count] == NULL) {
            closedir(d);
            return 1;
        }
        snprintf(names[count], len, "%s/%s", dir, e->d_name);
        count++;
    }
    closedir(d);
    if (count > 0u) {
        qsort(names, count, sizeof(*names), cmp_names);
    }
    int rc = 0;
    for (size_t i = 0; i < count; i++) {
        struct stat st;
        if (stat(names[i], &st) == 0 && S_ISREG(st.st_mode)) {
            rc |= run_file(names[i]);
        }
        free(names[i]);
    }
    free(names);
    return rc;
}

int main(int argc, char **argv)
{
    int rc = 0;
    (void)LLVMFuzzerTestOneInput(NULL, 0);
    for (int i = 1; i < argc; i++) {
        const char *arg = argv[i];
        bool optional = arg[0] == '?';
        if (optional) {
            arg++;
        }
        struct stat st;
        if (stat(arg, &st) != 0) {
            if (!optional) {
                fprintf(stderr, "replay: missing %s\n", arg);
                rc = 1;
            }
            continue;
        }
        size_t before = g_runs;
        rc |= S_ISDIR(st.st_mode) ? run_dir(arg) : run_file(arg);
        printf("replay: %zu inputs from %s\n", g_runs - before, arg);
    }
    if (g_runs == 0u) {
        fprintf(stderr, "replay: no inputs\n");
        return 1;
    }
    printf("replay: %zu inputs, all invariants held\n", g_runs);
    return rc;
}
