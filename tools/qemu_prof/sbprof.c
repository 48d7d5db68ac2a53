/* SPDX-License-Identifier: MIT */
/* sbprof: a QEMU TCG plugin that counts executed guest instructions per
 * address inside windows the firmware marks by calling empty functions:
 *   win0=ADDR / win1=ADDR  open window 0 / 1 (the marker function's address)
 *   off=ADDR               closes the open window
 *   out=FILE               where the per-address counts go at exit
 * Flash 0x08000000..+1 MiB is covered. Output lines: "<win> 0x<addr> <count>".
 * tools/qemu_prof/sbprof.py maps them to functions. Host tool (libc, no
 * firmware constraints). */
#include "qemu_plugin_api.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

QEMU_PLUGIN_EXPORT int qemu_plugin_version = QEMU_PLUGIN_VERSION;

#define BASE 0x08000000ull
#define SPAN (1u << 20)
#define SLOTS (SPAN / 2u)
#define WINS 2

static uint64_t s_cnt[SLOTS];
static uint64_t s_snap[SLOTS];
static uint64_t s_acc[WINS][SLOTS];
static uint64_t s_mark[WINS + 1];
static int s_open = -1;
static char s_out[512] = "sbprof.txt";

static void on_mark(unsigned int vcpu, void *ud)
{
    (void)vcpu;
    int w = (int)(intptr_t)ud;
    if (w < WINS) {
        memcpy(s_snap, s_cnt, sizeof(s_cnt));
        s_open = w;
    } else if (s_open >= 0) {
        uint64_t *acc = s_acc[s_open];
        for (size_t i = 0; i < SLOTS; i++) {
            acc[i] += s_cnt[i] - s_snap[i];
        }
        s_open = -1;
    }
}

static void on_tb(qemu_plugin_id_t id, struct qemu_plugin_tb *tb)
{
    (void)id;
    size_t n = qemu_plugin_tb_n_insns(tb);
    for (size_t i = 0; i < n; i++) {
        struct qemu_plugin_insn *insn = qemu_plugin_tb_get_insn(tb, i);
        uint64_t va = qemu_plugin_insn_vaddr(insn);
        if (va < BASE || va >= BASE + SPAN) {
            continue;
        }
        for (int w = 0; w <= WINS; w++) {
            if (s_mark[w] != 0 && va == s_mark[w]) {
                qemu_plugin_register_vcpu_insn_exec_cb(insn, on_mark, QEMU_PLUGIN_CB_NO_REGS,
                                                       (void *)(intptr_t)w);
            }
        }
        qemu_plugin_register_vcpu_insn_exec_inline(insn, QEMU_PLUGIN_INLINE_ADD_U64,
                                                   &s_cnt[(va - BASE) / 2u], 1);
    }
}

static void on_exit_cb(qemu_plugin_id_t id, void *ud)
{
    (void)id;
    (void)ud;
    FILE *f = fopen(s_out, "w");
    if (f == NULL) {
        qemu_plugin_outs("sbprof: cannot write output\n");
        return;
    }
    for (int w = 0; w < WINS; w++) {
        for (size_t i = 0; i < SLOTS; i++) {
            if (s_acc[w][i] != 0) {
                fprintf(f, "%d 0x%08llx %llu\n", w, (unsigned long long)(BASE + 2u * i),
                        (unsigned long long)s_acc[w][i]);
            }
        }
    }
    fclose(f);
}

QEMU_PLUGIN_EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info, int argc,
                                           char **argv);
QEMU_PLUGIN_EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info, int argc,
                                           char **argv)
{
    (void)info;
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i];
        if (strncmp(a, "win0=", 5) == 0) {
            s_mark[0] = strtoull(a + 5, NULL, 0) & ~1ull;
        } else if (strncmp(a, "win1=", 5) == 0) {
            s_mark[1] = strtoull(a + 5, NULL, 0) & ~1ull;
        } else if (strncmp(a, "off=", 4) == 0) {
            s_mark[WINS] = strtoull(a + 4, NULL, 0) & ~1ull;
        } else if (strncmp(a, "out=", 4) == 0) {
            snprintf(s_out, sizeof(s_out), "%s", a + 4);
        }
    }
    qemu_plugin_register_vcpu_tb_trans_cb(id, on_tb);
    qemu_plugin_register_atexit_cb(id, on_exit_cb, NULL);
    return 0;
}
