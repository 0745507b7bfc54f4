/* Host test of the C driver (sw/ridgeflow_driver.c) on a register model in memory:
 * the driver's calls, in order, with the register values they must write and read.
 * Prints the register offsets from the generated header (checked against the
 * register map by tests/sw/test_driver.py) and "driver: ok". */
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>

#include "ridgeflow_driver.h"
#include "ridgeflow_regs.h"

static uint32_t regs[64];
static unsigned writes;

static uint32_t model_read(void *ctx, uint32_t offset)
{
    (void)ctx;
    return regs[offset / 4];
}

static void model_write(void *ctx, uint32_t offset, uint32_t value)
{
    (void)ctx;
    writes++;
    if (offset == offsetof(ridgeflow_t, status) || offset == offsetof(ridgeflow_t, irq_status))
        regs[offset / 4] &= ~value;                 /* write 1 to clear */
    else
        regs[offset / 4] = value;
}

#define CHECK(cond) do { if (!(cond)) { printf("driver: FAIL %s (line %d)\n", #cond, \
                                                __LINE__); exit(1); } } while (0)
#define OFF(r) printf("offset %s %u\n", #r, (unsigned)offsetof(ridgeflow_t, r))

int main(void)
{
    ridgeflow_dev dev;
    ridgeflow_counters c;
    ridgeflow_ego_motion e;
    OFF(id); OFF(max_size); OFF(control); OFF(frame_size); OFF(status); OFF(frames_in);
    OFF(frames_flow); OFF(frames_bad); OFF(frames_mask); OFF(yaw); OFF(translation);
    OFF(flow_clamped); OFF(store_base); OFF(irq_enable); OFF(irq_status);
    ridgeflow_bind(&dev, model_read, model_write, NULL);
    CHECK(ridgeflow_init(&dev) == RIDGEFLOW_ERR_ID && writes == 0);   /* nothing there */
    regs[offsetof(ridgeflow_t, id) / 4] = RIDGEFLOW__ID__ID_reset;
    regs[offsetof(ridgeflow_t, max_size) / 4] = 640 | 480u << 16;
    regs[offsetof(ridgeflow_t, control) / 4] = 1;
    regs[offsetof(ridgeflow_t, status) / 4] = RIDGEFLOW__STATUS__SHORT_LINE_bm |
                                              RIDGEFLOW__STATUS__STORE_UNDERRUN_bm;
    CHECK(ridgeflow_init(&dev) == RIDGEFLOW_OK);
    CHECK(dev.max_width == 640 && dev.max_height == 480);
    CHECK(regs[offsetof(ridgeflow_t, control) / 4] == 0);            /* stopped */
    CHECK(regs[offsetof(ridgeflow_t, status) / 4] == 0);             /* cleared */
    CHECK(ridgeflow_set_frame_size(&dev, 641, 480) == RIDGEFLOW_ERR_SIZE);
    CHECK(ridgeflow_set_frame_size(&dev, 320, 0) == RIDGEFLOW_ERR_SIZE);
    CHECK(ridgeflow_set_frame_size(&dev, 320, 240) == RIDGEFLOW_OK);
    CHECK(regs[offsetof(ridgeflow_t, frame_size) / 4] == (320 | 240u << 16));
    CHECK(ridgeflow_set_store_base(&dev, 0x10000800u) == RIDGEFLOW_ERR_ALIGN);
    CHECK(regs[offsetof(ridgeflow_t, store_base) / 4] == 0);
    CHECK(ridgeflow_set_store_base(&dev, 0x10000000u) == RIDGEFLOW_OK);
    CHECK(regs[offsetof(ridgeflow_t, store_base) / 4] == 0x10000000u);
    ridgeflow_enable_interrupts(&dev, 0xFFFFFFFFu);
    CHECK(regs[offsetof(ridgeflow_t, irq_enable) / 4] == 7);
    ridgeflow_start(&dev);
    CHECK(regs[offsetof(ridgeflow_t, control) / 4] == RIDGEFLOW__CONTROL__ENABLE_bm);
    writes = 0;
    CHECK(ridgeflow_take_interrupts(&dev) == 0 && writes == 0);     /* nothing pending */
    regs[offsetof(ridgeflow_t, irq_status) / 4] = RIDGEFLOW__IRQ_STATUS__FLOW_DONE_bm |
                                                  RIDGEFLOW__IRQ_STATUS__ERROR_bm;
    CHECK(ridgeflow_take_interrupts(&dev) == 5 && writes == 1);
    CHECK(regs[offsetof(ridgeflow_t, irq_status) / 4] == 0);
    regs[offsetof(ridgeflow_t, status) / 4] = RIDGEFLOW__STATUS__EARLY_END_bm;
    CHECK(ridgeflow_status(&dev) == RIDGEFLOW__STATUS__EARLY_END_bm);
    ridgeflow_clear_status(&dev, RIDGEFLOW__STATUS__EARLY_END_bm);
    CHECK(ridgeflow_status(&dev) == 0);
    regs[offsetof(ridgeflow_t, frames_in) / 4] = 7;
    regs[offsetof(ridgeflow_t, frames_flow) / 4] = 6;
    regs[offsetof(ridgeflow_t, frames_bad) / 4] = 1;
    regs[offsetof(ridgeflow_t, frames_mask) / 4] = 5;
    ridgeflow_read_counters(&dev, &c);
    CHECK(c.frames_in == 7 && c.frames_flow == 6 && c.frames_bad == 1 && c.frames_mask == 5);
    regs[offsetof(ridgeflow_t, yaw) / 4] = 0xFFFFFF38u;               /* -200 */
    regs[offsetof(ridgeflow_t, translation) / 4] = 0x80000000u;       /* INT32_MIN */
    ridgeflow_read_ego_motion(&dev, &e);
    CHECK(e.rho == -200 && e.k == INT32_MIN);
    regs[offsetof(ridgeflow_t, flow_clamped) / 4] = 3072;
    CHECK(ridgeflow_flow_clamped(&dev) == 3072);
    {   /* u = -5, v = 300, valid, not clamped, confidence 11 */
        uint64_t w = (uint64_t)0xFFFBu | (uint64_t)300u << 16 | (uint64_t)1u << 32
                     | (uint64_t)11u << 34;
        CHECK(RIDGEFLOW_FLOW_U(w) == -5 && RIDGEFLOW_FLOW_V(w) == 300);
        CHECK(RIDGEFLOW_FLOW_VALID(w) == 1 && RIDGEFLOW_FLOW_CLAMPED(w) == 0);
        CHECK(RIDGEFLOW_FLOW_CONFIDENCE(w) == 11);
        CHECK(RIDGEFLOW_FLOW_CLAMPED(w | (uint64_t)1u << 33) == 1);
    }
    ridgeflow_stop(&dev);
    CHECK(regs[offsetof(ridgeflow_t, control) / 4] == 0);
    printf("driver: ok\n");
    return 0;
}
