/* SPDX-License-Identifier: MIT */
/* Shared by the host backends (stub, Linux): see uart_inplace.c. */
#ifndef SB_HAL_HOST_UART_INPLACE_H
#define SB_HAL_HOST_UART_INPLACE_H

#include "hal/hal.h"

/* Empties the transmit queues and detaches the receive storage. */
void uart_inplace_reset(void);
/* Bytes committed to id's transmit queue and not yet written. */
size_t uart_inplace_tx_queued(hal_uart_id_t id);

#endif
