/* SPDX-License-Identifier: MIT */
/* SB_STM32_DRIVE=canopen: the wheel drives are two single-axis CiA 402
 * drives on bxCAN1 (board.h: node ids, counts per revolution, wheel
 * circumference), run by the shared CANopen master (hal/canopen). Wheel w
 * is node index w of the master.
 *
 * Timing: app.c calls hal_drive_set_speed(L), hal_drive_set_speed(R) and
 * then hal_drive_enable() once per 10 ms control tick. hal_drive_enable()
 * does the CAN work of the tick: received frames into the master (read in
 * the driver's RX ring), co_master_step (timeouts, heartbeats,
 * configuration) and co_master_tick (one RPDO per drive, zeros included
 * (MS-8), then SYNC); the master builds its frames in the driver's TX
 * ring, which feeds the mailboxes. Bound: BOARD_CAN_RX_RING frames in per
 * call, each answered by at most one frame, plus the tick's frames. */
#ifndef STM32F4_MOTOR_CAN_H
#define STM32F4_MOTOR_CAN_H

#include "canopen.h"

/* The master (diagnostics and host tests). */
const co_master_t *stm32_can_master(void);
/* Frames the master produced that the driver refused (controller down or
 * bus-off). */
uint32_t stm32_can_master_dropped(void);

#endif
