/* SPDX-License-Identifier: MIT */
/* Scenario runner (docs/simulator.md): a line-oriented script of timed
 * plant actions, a scripted Core client that talks to the firmware through
 * an in-process byte pipe (the real deframer and dispatcher), UART fault
 * injection and checks. Host code. */
#ifndef SIM_SCENARIO_H
#define SIM_SCENARIO_H

#include <stdio.h>

#include "plant.h"
#include "slambase/app.h"

#define SCN_LINES_MAX 1024
#define SCN_ARGS_MAX 24

typedef struct {
    int line_no;
    bool timed;        /* "at T" or "from T1 to T2" */
    bool ranged;       /* "from T1 to T2" */
    uint32_t t_ms;
    uint32_t t_end_ms;
    int argc;
    char *argv[SCN_ARGS_MAX];
    char text[200];    /* the line as written, for reports */
    char buf[200];     /* token storage */
} scn_line_t;

typedef struct {
    const char *path;
    scn_line_t lines[SCN_LINES_MAX];
    int n;
    uint32_t end_ms;
    bool end_given;
} scn_t;

/* Loads and validates a scenario. Returns 0, or -1 with a message in err. */
int scn_load(scn_t *s, const char *path, char *err, size_t cap);

/* Applies the untimed (setup) lines that touch only the plant: walls,
 * cliffs, dock, battery... (slambase-sim --world). Client lines are ignored. */
void scn_apply_world(const scn_t *s, plant_t *p);

typedef struct {
    bool realtime;     /* pace to the wall clock */
    FILE *truth;       /* ground truth CSV at 100 Hz, or NULL */
    FILE *odom;        /* client odometry CSV, or NULL */
    bool verbose;
    uint64_t seed;
} scn_opts_t;

typedef struct {
    int passed;
    int failed;
    uint32_t sim_ms;
    double wall_s;
    unsigned long requests;
    unsigned long answers;
    unsigned long timeouts;
    double odom_err_mm;  /* final |odometry - truth| position error */
    double quant_bound_mm;
    double path_m;
} scn_result_t;

/* Runs the scenario against the firmware (app_init is called inside) and
 * the plant. Prints every check and "N passed, M failed". */
int scn_run(const scn_t *s, app_t *app, plant_t *plant, const scn_opts_t *opt, scn_result_t *res);

#endif
