/* SPDX-License-Identifier: MIT */
/* basectl service: the service link (docs/service.md) — configuration,
 * identity, diagnostics, restart. */
#ifndef BASECTL_SERVICE_H
#define BASECTL_SERVICE_H

#include "basectl.h"

/* argv[0] is the first word after "service" (config, identity, diag,
 * restart). Returns a BC_EXIT_* code. */
int bc_cmd_service(bc_link_t *l, bc_out_t *o, int argc, const char *const argv[]);

#endif
