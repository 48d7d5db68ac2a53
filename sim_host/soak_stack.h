/* SPDX-License-Identifier: MIT */
/* Soak: runs a function on a stack of its own, painted with a pattern
 * beforehand, so that the deepest use (the high-water mark) can be read
 * from the paint left untouched (ucontext: makecontext/swapcontext). Host
 * code; single instance. */
#ifndef SIM_SOAK_STACK_H
#define SIM_SOAK_STACK_H

#include <stddef.h>

#define SOAK_STACK_BYTES 65536u

/* Paints the stack and prepares fn(arg) to run on it. */
void soak_stack_init(void (*fn)(void *arg), void *arg);
/* Runs fn(arg) once on the painted stack and returns here. */
void soak_stack_run(void);
/* Bytes of the painted stack ever written, counted from its top. */
size_t soak_stack_mark(void);

#endif
