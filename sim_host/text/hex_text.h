/* SPDX-License-Identifier: MIT */
/* Hex digits for the host tools (configuration blob text, basectl's raw
 * frames). */
#ifndef SB_HOST_HEX_TEXT_H
#define SB_HOST_HEX_TEXT_H

/* Value of the hex digit c (0-9, a-f, A-F), -1 when c is none. */
int hex_digit_value(char c);

/* The lower-case digit of v & 15. */
char hex_digit(unsigned v);

#endif
