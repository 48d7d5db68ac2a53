/* SPDX-License-Identifier: MIT */
/* Painted stack: see soak_stack.h. The stack grows down on every target the
 * simulator runs on (x86-64, AArch64), so the mark is the distance from the
 * top to the lowest byte that no longer holds the paint. */
#include "soak_stack.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <ucontext.h>

#define PAINT 0xA5u

static _Alignas(64) uint8_t g_stack[SOAK_STACK_BYTES];
static ucontext_t g_main;
static ucontext_t g_task;
static void (*g_fn)(void *arg);
static void *g_arg;

static void trampoline(void)
{
    for (;;) {
        g_fn(g_arg);
        (void)swapcontext(&g_task, &g_main);
    }
}

void soak_stack_init(void (*fn)(void *arg), void *arg)
{
    memset(g_stack, PAINT, sizeof(g_stack));
    g_fn = fn;
    g_arg = arg;
    if (getcontext(&g_task) != 0) {
        abort();
    }
    g_task.uc_stack.ss_sp = g_stack;
    g_task.uc_stack.ss_size = sizeof(g_stack);
    g_task.uc_link = NULL;
    makecontext(&g_task, trampoline, 0);
}

void soak_stack_run(void)
{
    if (swapcontext(&g_main, &g_task) != 0) {
        abort();
    }
}

size_t soak_stack_mark(void)
{
    size_t i = 0;
    while (i < sizeof(g_stack) && g_stack[i] == PAINT) {
        i++;
    }
    return sizeof(g_stack) - i;
}
