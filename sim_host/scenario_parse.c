/* SPDX-License-Identifier: MIT */
/* Scenario scripts: reading a file into lines ("at T", "from T1 to T2",
 * "end T"), validating every command against the command table, and the
 * word parsers the commands share. See scenario.h and docs/simulator.md. */
#include "scenario_internal.h"

#include <ctype.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "host_parse.h"

/* ======================================================================
 * Words
 * ====================================================================== */

bool scn_dur_ms(const char *s, uint32_t *ms)
{
    if (s == NULL) {
        return false;
    }
    char tmp[64];
    snprintf(tmp, sizeof(tmp), "%s", s);
    size_t n = strlen(tmp);
    double scale = 1000.0;
    if (n > 2u && strcmp(&tmp[n - 2u], "ms") == 0) {
        tmp[n - 2u] = '\0';
        scale = 1.0;
    } else if (n > 1u && tmp[n - 1u] == 's') {
        tmp[n - 1u] = '\0';
    }
    double v = 0.0;
    if (!host_parse_double(tmp, &v) || v < 0.0 || v * scale > 4.0e9) {
        return false;
    }
    *ms = (uint32_t)llround(v * scale);
    return true;
}

int scn_wheel_sel(const char *s)
{
    static const struct {
        const char *name;
        int wheels;
    } k[] = {{"left", 1}, {"right", 2}, {"both", 3}};
    for (size_t i = 0; s != NULL && i < sizeof(k) / sizeof(k[0]); i++) {
        if (strcmp(s, k[i].name) == 0) {
            return k[i].wheels;
        }
    }
    return -1;
}

int scn_onoff(const char *s)
{
    static const struct {
        const char *name;
        int mode;
    } k[] = {{"on", 1},  {"yes", 1}, {"true", 1},  {"off", 0},
             {"no", 0},  {"false", 0}, {"auto", 2}};
    for (size_t i = 0; s != NULL && i < sizeof(k) / sizeof(k[0]); i++) {
        if (strcmp(s, k[i].name) == 0) {
            return k[i].mode;
        }
    }
    return -1;
}

/* ======================================================================
 * Loading
 * ====================================================================== */

/* Trims the comment and the blanks around a line read from the file; the
 * result points into line. */
static char *trim(char *line)
{
    char *hash = strchr(line, '#');
    if (hash != NULL) {
        *hash = '\0';
    }
    size_t L = strlen(line);
    while (L > 0u && isspace((unsigned char)line[L - 1u])) {
        line[--L] = '\0';
    }
    char *st = line;
    while (isspace((unsigned char)*st)) {
        st++;
    }
    return st;
}

/* Splits text (copied into ln->buf) into ln's words, taking off the time
 * prefix ("at T", "from T1 to T2"). Returns NULL or an error text. */
static const char *split_line(scn_line_t *ln, const char *text)
{
    if (strlen(text) >= sizeof(ln->buf)) {
        return "line too long";
    }
    memcpy(ln->buf, text, strlen(text) + 1u);
    char *tok[SCN_ARGS_MAX + 4] = {NULL};
    int nt = 0;
    char *save = NULL;
    for (char *t = strtok_r(ln->buf, " \t", &save); t != NULL; t = strtok_r(NULL, " \t", &save)) {
        if (nt >= SCN_ARGS_MAX + 4) {
            return "too many words";
        }
        tok[nt++] = t;
    }
    if (nt == 0) {
        return "no words"; /* cannot happen: trim() left a non-blank */
    }
    int first = 0;
    if (strcmp(tok[0], "at") == 0) {
        if (nt < 3 || !scn_dur_ms(tok[1], &ln->t_ms)) {
            return "'at TIME COMMAND ...'";
        }
        ln->timed = true;
        first = 2;
    } else if (strcmp(tok[0], "from") == 0) {
        if (nt < 6 || !scn_dur_ms(tok[1], &ln->t_ms) || strcmp(tok[2], "to") != 0 ||
            !scn_dur_ms(tok[3], &ln->t_end_ms) || ln->t_end_ms < ln->t_ms ||
            strcmp(tok[4], "expect") != 0) {
            return "'from T1 to T2 expect ...'";
        }
        ln->timed = true;
        ln->ranged = true;
        first = 4;
    }
    if (nt - first > SCN_ARGS_MAX) {
        return "too many words";
    }
    ln->argc = nt - first;
    for (int i = 0; i < ln->argc; i++) {
        ln->argv[i] = tok[first + i];
    }
    /* the text for reports: the command part */
    size_t off = 0;
    for (int i = 0; i < ln->argc && off < sizeof(ln->text); i++) {
        off += (size_t)snprintf(&ln->text[off], sizeof(ln->text) - off, "%s%s", i ? " " : "",
                                ln->argv[i]);
    }
    return NULL;
}

/* Takes in one non-blank line. Returns 0, or -1 with a message in err. */
static int load_line(scn_t *s, int no, const char *text, uint32_t *last, char *err, size_t cap)
{
    if (s->n >= SCN_LINES_MAX) {
        snprintf(err, cap, "%s:%d: too many lines", s->path, no);
        return -1;
    }
    scn_line_t *ln = &s->lines[s->n];
    memset(ln, 0, sizeof(*ln));
    ln->line_no = no;
    const char *e = split_line(ln, text);
    if (e != NULL) {
        snprintf(err, cap, "%s:%d: %s", s->path, no, e);
        return -1;
    }
    /* "end TIME" / "at TIME end": the run length, not a command */
    if (strcmp(ln->argv[0], "end") == 0) {
        uint32_t t = ln->t_ms;
        if (!ln->timed && (ln->argc != 2 || !scn_dur_ms(ln->argv[1], &t))) {
            snprintf(err, cap, "%s:%d: 'end TIME' or 'at TIME end'", s->path, no);
            return -1;
        }
        s->end_ms = t;
        s->end_given = true;
        return 0;
    }
    plant_t scratch;
    plant_init(&scratch);
    e = scn_exec(NULL, &scratch, ln);
    if (e != NULL) {
        snprintf(err, cap, "%s:%d: %s: %s", s->path, no, ln->text, e);
        return -1;
    }
    uint32_t t_last = ln->ranged ? ln->t_end_ms : ln->t_ms;
    if (t_last > *last) {
        *last = t_last;
    }
    s->n++;
    return 0;
}

int scn_load(scn_t *s, const char *path, char *err, size_t cap)
{
    memset(s, 0, sizeof(*s));
    s->path = path;
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        snprintf(err, cap, "cannot open %s: %s", path, strerror(errno));
        return -1;
    }
    char line[400];
    int no = 0;
    uint32_t last = 0;
    int rc = 0;
    while (rc == 0 && fgets(line, sizeof(line), f) != NULL) {
        no++;
        const char *text = trim(line);
        if (*text != '\0') {
            rc = load_line(s, no, text, &last, err, cap);
        }
    }
    fclose(f);
    if (rc == 0 && !s->end_given) {
        s->end_ms = last + 500u;
    }
    return rc;
}
