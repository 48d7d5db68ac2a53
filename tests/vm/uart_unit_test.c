/* SPDX-License-Identifier: MIT */
/* Host unit test (label unit-linux) of hal/linux/uart_termios.c: the rate
 * selection (standard Bnnn vs BOTHER), the termios2 programming read back
 * from a pseudo-terminal (which keeps whatever rate it is given, as a
 * USB-serial driver reports what its divider makes), and the reopen
 * cadence of the port object with an explicit clock. */
#include "uart_termios.h"

#include <asm/termbits.h>
#include <errno.h>
#include <fcntl.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cmocka.h>

static void rates_standard_and_custom(void **state)
{
    (void)state;
    static const struct {
        uint32_t baud;
        uint32_t code;
    } std[] = {{9600u, B9600},     {19200u, B19200},   {38400u, B38400},  {57600u, B57600},
               {115200u, B115200}, {230400u, B230400}, {460800u, B460800}, {921600u, B921600}};
    for (size_t i = 0; i < sizeof(std) / sizeof(std[0]); i++) {
        sb_tty_rate_kind_t k = SB_TTY_RATE_CUSTOM;
        uint32_t code = 0;
        assert_int_equal(sb_tty_rate_select(std[i].baud, &k, &code), 0);
        assert_int_equal(k, SB_TTY_RATE_STANDARD);
        assert_int_equal(code, std[i].code);
    }
    /* protocol.md §1: 256000 has no Bnnn constant */
    const uint32_t custom[] = {256000u, 250000u, 128000u, 1843200u};
    for (size_t i = 0; i < sizeof(custom) / sizeof(custom[0]); i++) {
        sb_tty_rate_kind_t k = SB_TTY_RATE_STANDARD;
        uint32_t code = 0;
        assert_int_equal(sb_tty_rate_select(custom[i], &k, &code), 0);
        assert_int_equal(k, SB_TTY_RATE_CUSTOM);
        assert_int_equal(code, BOTHER);
    }
    sb_tty_rate_kind_t k;
    uint32_t code;
    assert_int_equal(sb_tty_rate_select(0u, &k, &code), -EINVAL);
    assert_int_equal(sb_tty_rate_select(49u, &k, &code), -EINVAL);
    assert_int_equal(sb_tty_rate_select(4000001u, &k, &code), -EINVAL);
    assert_int_equal(sb_tty_rate_select(50u, &k, &code), 0);
    assert_int_equal(sb_tty_rate_select(4000000u, &k, &code), 0);
}

static void gone_errors(void **state)
{
    (void)state;
    assert_true(sb_tty_err_gone(EIO));
    assert_true(sb_tty_err_gone(ENODEV));
    assert_true(sb_tty_err_gone(ENXIO));
    assert_false(sb_tty_err_gone(EAGAIN));
    assert_false(sb_tty_err_gone(EINTR));
    assert_false(sb_tty_err_gone(ENOENT));
}

static int open_master(char *slave, size_t cap)
{
    int m = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
    assert_true(m >= 0);
    assert_int_equal(grantpt(m), 0);
    assert_int_equal(unlockpt(m), 0);
    assert_int_equal(ptsname_r(m, slave, cap), 0);
    return m;
}

static void check_tty(int fd, uint32_t baud, uint32_t cbaud)
{
    struct termios2 t;
    assert_int_equal(ioctl(fd, TCGETS2, &t), 0);
    assert_int_equal(t.c_cflag & CBAUD, cbaud);
    assert_int_equal(t.c_ospeed, baud);
    assert_int_equal(t.c_ispeed, baud);
    assert_int_equal(t.c_cflag & CSIZE, CS8);
    assert_int_equal(t.c_cflag & (PARENB | CSTOPB | CRTSCTS), 0);
    assert_int_equal(t.c_cflag & (CLOCAL | CREAD), CLOCAL | CREAD);
    assert_int_equal(t.c_lflag & (ICANON | ECHO | ISIG), 0);
    assert_int_equal(t.c_iflag & (IXON | ICRNL), 0);
    assert_int_equal(t.c_oflag & OPOST, 0);
    assert_int_equal(t.c_cc[VMIN], 0);
    assert_int_equal(t.c_cc[VTIME], 0);
    assert_true((fcntl(fd, F_GETFL) & O_NONBLOCK) != 0);
}

static void pty_programmed_and_raw(void **state)
{
    (void)state;
    char slave[128];
    int m = open_master(slave, sizeof(slave));
    int fd = sb_tty_open_fd(slave, 256000u);
    assert_true(fd >= 0);
    check_tty(fd, 256000u, BOTHER);
    uint32_t got = 0;
    assert_int_equal(sb_tty_get_rate(fd, &got), 0);
    assert_int_equal(got, 256000u);
    assert_int_equal(sb_tty_configure(fd, 115200u), 0);
    check_tty(fd, 115200u, B115200);
    assert_int_equal(sb_tty_configure(fd, 921600u), 0);
    check_tty(fd, 921600u, B921600);
    assert_int_equal(sb_tty_configure(fd, 12u), -EINVAL);
    /* raw: bytes that a cooked tty would eat go through unchanged */
    const uint8_t bytes[] = {0xA5, 0x0D, 0x0A, 0x03, 0x11, 0x13, 0x7F, 0x00};
    assert_int_equal(write(m, bytes, sizeof(bytes)), (ssize_t)sizeof(bytes));
    uint8_t buf[16];
    ssize_t n = 0;
    for (int tries = 0; tries < 200 && n < (ssize_t)sizeof(bytes); tries++) {
        ssize_t r = read(fd, buf + n, sizeof(buf) - (size_t)n);
        if (r > 0) {
            n += r;
        } else {
            usleep(1000);
        }
    }
    assert_int_equal(n, (ssize_t)sizeof(bytes));
    assert_memory_equal(buf, bytes, sizeof(bytes));
    /* non-blocking, idle: returns at once */
    assert_true(read(fd, buf, sizeof(buf)) <= 0);
    close(fd);
    close(m);
    assert_int_equal(sb_tty_open_fd("/nonexistent/tty", 115200u), -ENOENT);
}

static void port_reopen_cadence(void **state)
{
    (void)state;
    char slave[128];
    int m = open_master(slave, sizeof(slave));
    char link[] = "/tmp/sb_tty_link_XXXXXX";
    int tmp = mkstemp(link);
    assert_true(tmp >= 0);
    close(tmp);
    unlink(link);
    assert_int_equal(symlink(slave, link), 0);
    sb_tty_port_t p;
    assert_int_equal(sb_tty_port_open(&p, link, 256000u), 0);
    int fd0 = p.fd;
    assert_true(sb_tty_port_ready(&p, 0u));
    assert_false(sb_tty_port_hung_up(&p));

    /* unplug: the device node vanishes with the master */
    close(m);
    uint8_t b;
    /* EIO on older kernels, 0 (like an idle raw tty) on newer ones; the
     * hang-up shows in poll() either way */
    ssize_t r0 = read(p.fd, &b, 1);
    assert_true(r0 == 0 || (r0 < 0 && sb_tty_err_gone(errno)));
    assert_true(sb_tty_port_hung_up(&p));
    sb_tty_port_lost(&p, 1000u);
    assert_int_equal(p.fd, fd0);     /* number kept, now the placeholder */
    assert_false(sb_tty_port_hung_up(&p));
    assert_int_equal(read(p.fd, &b, 1), -1);
    assert_int_equal(errno, EAGAIN); /* placeholder: never readable */
    assert_int_equal(p.losses, 1);
    sb_tty_port_lost(&p, 1001u);     /* twice: counted once */
    assert_int_equal(p.losses, 1);
    assert_false(sb_tty_port_ready(&p, 1000u));
    assert_false(sb_tty_port_ready(&p, 1499u));
    assert_int_equal(p.attempts, 0);
    assert_false(sb_tty_port_ready(&p, 1500u)); /* still absent */
    assert_int_equal(p.attempts, 1);
    assert_false(sb_tty_port_ready(&p, 1600u));
    assert_false(sb_tty_port_ready(&p, 1999u));
    assert_int_equal(p.attempts, 1);

    /* replug under the same name (a udev by-id link) */
    m = open_master(slave, sizeof(slave));
    unlink(link);
    assert_int_equal(symlink(slave, link), 0);
    assert_true(sb_tty_port_ready(&p, 2000u));
    assert_int_equal(p.attempts, 2);
    assert_int_equal(p.reopens, 1);
    assert_int_equal(p.fd, fd0);
    check_tty(p.fd, 256000u, BOTHER); /* the rate survives the reopen */
    assert_int_equal(write(m, "x", 1), 1);
    ssize_t r = -1;
    for (int tries = 0; tries < 200 && r != 1; tries++) {
        r = read(p.fd, &b, 1);
        if (r != 1) {
            usleep(1000);
        }
    }
    assert_int_equal(r, 1);
    assert_int_equal(b, 'x');
    sb_tty_port_close(&p);
    close(m);
    unlink(link);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(rates_standard_and_custom),
        cmocka_unit_test(gone_errors),
        cmocka_unit_test(pty_programmed_and_raw),
        cmocka_unit_test(port_reopen_cadence),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
