/**
 * @file rwp_sim.c
 * @brief The compiled rig firmware (build/rwp.elf) on a simulated ATmega328P
 *        at 16 MHz (simavr), coupled in lock-step to a plant that lives
 *        elsewhere (pipeline/vrig/simavr_firmware.py).
 *
 * The partner drives this program over stdin/stdout with fixed binary
 * records (little-endian), one exchange per slice of simulated time:
 *
 *   request:  u8 op (0 run, 1 reset then run, 2 quit), u8 pulse (1: a rising
 *             edge on pin 2 at pulse_us), u16 n_in, u16 run_us, u16 pulse_us,
 *             f64 adc_start, f64 adc_end, then n_in bytes for the UART
 *             (host -> rig).
 *   reply:    f32 duty1, f32 on1, f32 duty2, f32 on2, u16 n_out, u8 n_marks,
 *             u8 status, u32 rx_delivered, u32 rx_consumed, u32 queued,
 *             u16 adc_code (the last code sampled in the slice, 0xFFFF: none),
 *             then n_out bytes (rig -> host), then n_marks records
 *             {u32 t_adc, u32 t_tick, u32 t_total, u32 t_start_lo} [cycles].
 *
 * duty is the signed PWM (-255..255, sign = direction relay) averaged over
 * the time the motor was driven in the slice, on the fraction of the slice
 * with a non-zero PWM (the board's switch open otherwise: no current), so
 * the mean voltage over the slice is v_max * duty/255 * on.
 *
 * adc_start and adc_end are the ADC's reading of the rod angle in counts,
 * real-valued (noise included, before the converter's floor), at the
 * slice's start and end. Each conversion samples it when it starts
 * (simavr's ADC_IRQ_OUT_TRIGGER; the AVR's sample-and-hold): linear in
 * between, floored, clipped to 0..1023 and given to simavr as the smallest
 * millivolts that simavr's floor(mV * 1023 / 5000) turns back into that
 * code. Host bytes wait in a queue and enter the UART at the line rate
 * (simavr's receive FIFO stands for the wire).
 * Timing markers (firmware RIG_TIMING_MARKERS): the sketch writes GPIOR0 =
 * 1 at the start of a control period's work, 2 after analogRead, 3 after
 * rig_tick, 0 after the outputs are written; GPIOR1 once per received byte
 * it consumed. The cycle counts between them include every interrupt that
 * ran meanwhile.
 *
 * No signal handling (Ctrl-C simply ends the process) and no uart_pty: the
 * partner owns the pseudo-terminal, so runs are deterministic.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>
#include <simavr/sim_io.h>
#include <simavr/avr_adc.h>
#include <simavr/avr_ioport.h>
#include <simavr/avr_uart.h>

#define F_CPU_HZ 16000000u
#define VREF_MV 5000u

/* ATmega328P data-space addresses. */
#define R_PORTB 0x25
#define R_PORTD 0x2B
#define R_GPIOR0 0x3E
#define R_GPIOR1 0x4A
#define R_TCCR1A 0x80
#define R_OCR1AL 0x88
#define R_OCR1BL 0x8A
#define R_UCSR0A 0xC0
#define R_UCSR0B 0xC1
#define R_UBRR0L 0xC4
#define R_UBRR0H 0xC5

#define MAX_OUT 8192
#define MAX_MARKS 64
#define QUEUE 65536

static avr_t *avr;
static avr_uart_t *uart;
static avr_irq_t *irq_rx, *irq_adc0, *irq_pin2;

/* the slice being run: the ADC reading's ends and the cycles they belong to */
static double adc_start, adc_end;
static avr_cycle_count_t slice_t0, slice_t1;
static uint16_t adc_sampled;        /* last code a conversion took (0xFFFF: none) */

static uint8_t out_buf[MAX_OUT];
static uint32_t n_out;
static uint8_t queue[QUEUE];
static uint32_t q_head, q_tail;     /* host bytes waiting for the wire */
static int xoff;                    /* simavr's RX FIFO is full */
static uint32_t rx_delivered, rx_consumed;

static avr_cycle_count_t mark_t[4];
static uint32_t marks[MAX_MARKS][4];
static uint8_t n_marks;

static void die(const char *msg)
{
    fprintf(stderr, "rwp_sim: %s\n", msg);
    exit(2);
}

static void on_uart_out(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    if (n_out < MAX_OUT) {
        out_buf[n_out++] = (uint8_t)value;
    }
}

static void on_xoff(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    if (value) {
        xoff = 1;
    }
}

static void on_xon(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    if (value) {
        xoff = 0;
    }
}

static void on_gpior0(struct avr_t *a, avr_io_addr_t addr, uint8_t v, void *param)
{
    (void)param;
    a->data[addr] = v;
    if (v < 4) {
        mark_t[v] = a->cycle;
    }
    if (v == 0 && n_marks < MAX_MARKS && mark_t[1] && mark_t[2] >= mark_t[1] && mark_t[3] >= mark_t[2]) {
        marks[n_marks][0] = (uint32_t)(mark_t[2] - mark_t[1]);
        marks[n_marks][1] = (uint32_t)(mark_t[3] - mark_t[2]);
        marks[n_marks][2] = (uint32_t)(mark_t[0] - mark_t[1]);
        marks[n_marks][3] = (uint32_t)mark_t[1];
        n_marks++;
        memset(mark_t, 0, sizeof mark_t);
    }
}

static void on_gpior1(struct avr_t *a, avr_io_addr_t addr, uint8_t v, void *param)
{
    (void)param;
    a->data[addr] = v;
    rx_consumed++;
}

/** simavr 1.6 counts a parity bit that 8N1 has not (11 bits a byte): use 10. */
static void fix_uart_byte_time(void)
{
    const uint32_t ubrr = avr->data[R_UBRR0L] | ((uint32_t)(avr->data[R_UBRR0H] & 0x0F) << 8);
    const int u2x = (avr->data[R_UCSR0A] >> 1) & 1;
    const avr_cycle_count_t per_bit = (avr_cycle_count_t)(ubrr + 1) * 8 * (u2x ? 1 : 2);
    if (avr->data[R_UCSR0B] & 0x18) { /* RXEN0 | TXEN0 */
        uart->cycles_per_byte = per_bit * 10;
    }
}

/** Signed PWM command on a Timer1 pin as analogWrite left it: OC1x or the port bit. */
static int pwm_of(uint8_t com_bit, uint8_t ocr_addr, uint8_t portb_bit, uint8_t dir_addr, uint8_t dir_bit)
{
    int duty;
    if (avr->data[R_TCCR1A] & (1u << com_bit)) {
        duty = avr->data[ocr_addr];
    } else {
        duty = (avr->data[R_PORTB] >> portb_bit) & 1 ? 255 : 0;
    }
    return (avr->data[dir_addr] >> dir_bit) & 1 ? -duty : duty;
}

static void feed_uart(void)
{
    if (!(avr->data[R_UCSR0B] & 0x10)) { /* receiver off (before Serial.begin): bytes lost */
        rx_delivered += q_tail - q_head;
        q_head = q_tail = 0;
        return;
    }
    while (!xoff && q_head != q_tail) {
        avr_raise_irq(irq_rx, queue[q_head++]);
        rx_delivered++;
    }
    if (q_head == q_tail) {
        q_head = q_tail = 0;
    }
}

static uint16_t adc_mv(uint16_t code)
{
    /* smallest mV with floor(mV * 1023 / 5000) == code (simavr's scaling) */
    return (uint16_t)(((uint32_t)code * VREF_MV + 1022u) / 1023u);
}

/** A conversion starts: hold the rod angle's reading of this instant on ADC0. */
static void on_adc_trigger(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)value;
    (void)param;
    double f = slice_t1 > slice_t0 ? (double)(avr->cycle - slice_t0) / (double)(slice_t1 - slice_t0) : 0.0;
    f = f < 0.0 ? 0.0 : (f > 1.0 ? 1.0 : f);
    const double a = floor(adc_start + f * (adc_end - adc_start));
    const uint16_t code = a < 0.0 ? 0 : (a > 1023.0 ? 1023 : (uint16_t)a);
    adc_sampled = code;
    avr_raise_irq(irq_adc0, adc_mv(code));
}

static int read_full(void *buf, size_t n)
{
    uint8_t *p = buf;
    while (n) {
        ssize_t r = read(0, p, n);
        if (r <= 0) {
            return 0;
        }
        p += r;
        n -= (size_t)r;
    }
    return 1;
}

static void write_full(int fd, const void *buf, size_t n)
{
    const uint8_t *p = buf;
    while (n) {
        ssize_t w = write(fd, p, n);
        if (w <= 0) {
            exit(0); /* partner gone */
        }
        p += w;
        n -= (size_t)w;
    }
}

#pragma pack(push, 1)
struct request {
    uint8_t op, pulse;
    uint16_t n_in, run_us, pulse_us;
    double adc_start, adc_end;
};
struct reply {
    float duty1, on1, duty2, on2;
    uint16_t n_out;
    uint8_t n_marks, status;
    uint32_t rx_delivered, rx_consumed, queued;
    uint16_t adc_code;
};
#pragma pack(pop)

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: rwp_sim FIRMWARE.elf   (lock-step records on stdin/stdout)\n");
        return 2;
    }
    /* The records own stdout: anything simavr prints goes to stderr. */
    const int out_fd = dup(1);
    dup2(2, 1);

    elf_firmware_t fw;
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(argv[1], &fw) != 0) {
        die("cannot read the ELF file");
    }
    avr = avr_make_mcu_by_name("atmega328p");
    if (!avr) {
        die("simavr has no atmega328p");
    }
    avr_init(avr);
    avr_load_firmware(avr, &fw);
    avr->frequency = F_CPU_HZ;
    avr->vcc = avr->avcc = avr->aref = VREF_MV;
    avr->log = LOG_WARNING;

    for (avr_io_t *io = avr->io_port; io; io = io->next) {
        if (io->kind && strcmp(io->kind, "uart") == 0 && ((avr_uart_t *)io)->name == '0') {
            uart = (avr_uart_t *)io;
        }
    }
    if (!uart) {
        die("no UART0 in simavr's atmega328p");
    }
    uint32_t flags = 0; /* no console echo, no sleeping while the sketch polls */
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    irq_rx = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), on_uart_out, 0);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), on_xoff, 0);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), on_xon, 0);
    irq_adc0 = avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_OUT_TRIGGER), on_adc_trigger, 0);
    irq_pin2 = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), IOPORT_IRQ_PIN2);
    avr_register_io_write(avr, R_GPIOR0, on_gpior0, 0);
    avr_register_io_write(avr, R_GPIOR1, on_gpior1, 0);

    struct request rq;
    uint8_t in_buf[65535];
    while (read_full(&rq, sizeof rq)) {
        if (rq.n_in && !read_full(in_buf, rq.n_in)) {
            break;
        }
        if (rq.op == 2) {
            break;
        }
        if (rq.op == 1) {
            avr_reset(avr);
            avr->data[R_GPIOR0] = 0;
            q_head = q_tail = 0;
            xoff = 0;
            memset(mark_t, 0, sizeof mark_t);
        }
        for (uint16_t i = 0; i < rq.n_in && q_tail < QUEUE; i++) {
            queue[q_tail++] = in_buf[i];
        }
        n_out = 0;
        n_marks = 0;

        const avr_cycle_count_t t0 = avr->cycle;
        const avr_cycle_count_t t_end = t0 + (avr_cycle_count_t)rq.run_us * (F_CPU_HZ / 1000000u);
        adc_start = rq.adc_start;
        adc_end = rq.adc_end;
        slice_t0 = t0;
        slice_t1 = t_end;
        adc_sampled = 0xFFFF;
        const avr_cycle_count_t t_pulse = t0 + (avr_cycle_count_t)rq.pulse_us * (F_CPU_HZ / 1000000u);
        int pulse_state = rq.pulse ? 0 : 2; /* 0 pending, 1 high, 2 done */
        double sum1 = 0, sum2 = 0, on1 = 0, on2 = 0;
        avr_cycle_count_t t_prev = t0;
        int p1 = pwm_of(7, R_OCR1AL, 1, R_PORTD, 7), p2 = pwm_of(5, R_OCR1BL, 2, R_PORTB, 0);
        uint8_t status = 0;
        while (avr->cycle < t_end) {
            fix_uart_byte_time();
            feed_uart();
            if (pulse_state == 0 && avr->cycle >= t_pulse) {
                avr_raise_irq(irq_pin2, 1);
                pulse_state = 1;
            } else if (pulse_state == 1 && avr->cycle >= t_pulse + 160) { /* a 10 us pulse */
                avr_raise_irq(irq_pin2, 0);
                pulse_state = 2;
            }
            const int st = avr_run(avr);
            const avr_cycle_count_t now = avr->cycle > t_end ? t_end : avr->cycle;
            const double dt = (double)(now - t_prev);
            if (p1) { sum1 += p1 * dt; on1 += dt; }
            if (p2) { sum2 += p2 * dt; on2 += dt; }
            t_prev = now;
            p1 = pwm_of(7, R_OCR1AL, 1, R_PORTD, 7);
            p2 = pwm_of(5, R_OCR1BL, 2, R_PORTB, 0);
            if (st == cpu_Done || st == cpu_Crashed) {
                status = 1;
                break;
            }
        }
        if (pulse_state == 1) {
            avr_raise_irq(irq_pin2, 0);
        }
        const double span = (double)(t_end - t0);
        struct reply rp;
        rp.duty1 = on1 > 0 ? (float)(sum1 / on1) : 0.0f;
        rp.on1 = (float)(on1 / span);
        rp.duty2 = on2 > 0 ? (float)(sum2 / on2) : 0.0f;
        rp.on2 = (float)(on2 / span);
        rp.n_out = (uint16_t)n_out;
        rp.n_marks = n_marks;
        rp.status = status;
        rp.rx_delivered = rx_delivered;
        rp.rx_consumed = rx_consumed;
        rp.queued = q_tail - q_head;
        rp.adc_code = adc_sampled;
        write_full(out_fd, &rp, sizeof rp);
        write_full(out_fd, out_buf, n_out);
        write_full(out_fd, marks, (size_t)n_marks * sizeof marks[0]);
    }
    return 0;
}
