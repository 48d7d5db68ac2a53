/* SPDX-License-Identifier: MIT */
#include "hex_text.h"

int hex_digit_value(char c)
{
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    if (c >= 'A' && c <= 'F') {
        return c - 'A' + 10;
    }
    return -1;
}

char hex_digit(unsigned v)
{
    return "0123456789abcdef"[v & 15u];
}
