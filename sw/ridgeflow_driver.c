/* The ridgeflow sensor driver (see ridgeflow_driver.h). */
#include <stddef.h>
#include <stdint.h>

#include "ridgeflow_driver.h"
#include "ridgeflow_regs.h"

#define REG(name) ((uint32_t)offsetof(ridgeflow_t, name))
#define FIELD(reg, field, value) \
    (((uint32_t)(value) << RIDGEFLOW__##reg##__##field##_bp) & RIDGEFLOW__##reg##__##field##_bm)
#define GET(reg, field, word) \
    (((uint32_t)(word) & RIDGEFLOW__##reg##__##field##_bm) >> RIDGEFLOW__##reg##__##field##_bp)

static uint32_t rd(ridgeflow_dev *dev, uint32_t offset)
{
    return dev->read32(dev->ctx, offset);
}

static void wr(ridgeflow_dev *dev, uint32_t offset, uint32_t value)
{
    dev->write32(dev->ctx, offset, value);
}

/* A 32-bit two's complement word as int32_t (portable: no implementation-defined cast). */
static int32_t to_signed(uint32_t word)
{
    return word & 0x80000000u ? -(int32_t)(~word) - 1 : (int32_t)word;
}

static uint32_t mmio_read(void *ctx, uint32_t offset)
{
    return *(volatile uint32_t *)((uintptr_t)ctx + offset);
}

static void mmio_write(void *ctx, uint32_t offset, uint32_t value)
{
    *(volatile uint32_t *)((uintptr_t)ctx + offset) = value;
}

void ridgeflow_bind(ridgeflow_dev *dev, ridgeflow_read_fn read32, ridgeflow_write_fn write32,
                    void *ctx)
{
    dev->read32 = read32;
    dev->write32 = write32;
    dev->ctx = ctx;
    dev->max_width = 0;
    dev->max_height = 0;
}

void ridgeflow_bind_mmio(ridgeflow_dev *dev, volatile void *base)
{
    ridgeflow_bind(dev, mmio_read, mmio_write, (void *)(uintptr_t)base);
}

int ridgeflow_init(ridgeflow_dev *dev)
{
    uint32_t size;
    if (GET(ID, ID, rd(dev, REG(id))) != RIDGEFLOW__ID__ID_reset)
        return RIDGEFLOW_ERR_ID;
    size = rd(dev, REG(max_size));
    dev->max_width = GET(MAX_SIZE, WIDTH, size);
    dev->max_height = GET(MAX_SIZE, HEIGHT, size);
    ridgeflow_stop(dev);
    ridgeflow_clear_status(dev, ridgeflow_status(dev));
    return RIDGEFLOW_OK;
}

int ridgeflow_set_store_base(ridgeflow_dev *dev, uint32_t base)
{
    if (base & ~(uint32_t)RIDGEFLOW__STORE_BASE__ADDR_bm)
        return RIDGEFLOW_ERR_ALIGN;
    wr(dev, REG(store_base), base);
    return RIDGEFLOW_OK;
}

int ridgeflow_set_frame_size(ridgeflow_dev *dev, uint32_t width, uint32_t height)
{
    if (width == 0 || height == 0 || width > dev->max_width || height > dev->max_height)
        return RIDGEFLOW_ERR_SIZE;
    wr(dev, REG(frame_size), FIELD(FRAME_SIZE, WIDTH, width) | FIELD(FRAME_SIZE, HEIGHT, height));
    return RIDGEFLOW_OK;
}

void ridgeflow_start(ridgeflow_dev *dev)
{
    wr(dev, REG(control), FIELD(CONTROL, ENABLE, 1));
}

void ridgeflow_stop(ridgeflow_dev *dev)
{
    wr(dev, REG(control), FIELD(CONTROL, ENABLE, 0));
}

void ridgeflow_enable_interrupts(ridgeflow_dev *dev, uint32_t events)
{
    wr(dev, REG(irq_enable), events & (RIDGEFLOW__IRQ_ENABLE__FLOW_DONE_bm |
                                       RIDGEFLOW__IRQ_ENABLE__MASK_DONE_bm |
                                       RIDGEFLOW__IRQ_ENABLE__ERROR_bm));
}

uint32_t ridgeflow_take_interrupts(ridgeflow_dev *dev)
{
    uint32_t events = rd(dev, REG(irq_status));
    if (events)
        wr(dev, REG(irq_status), events);
    return events;
}

uint32_t ridgeflow_status(ridgeflow_dev *dev)
{
    return rd(dev, REG(status));
}

void ridgeflow_clear_status(ridgeflow_dev *dev, uint32_t flags)
{
    wr(dev, REG(status), flags);
}

void ridgeflow_read_counters(ridgeflow_dev *dev, ridgeflow_counters *counters)
{
    counters->frames_in = GET(FRAMES_IN, COUNT, rd(dev, REG(frames_in)));
    counters->frames_flow = GET(FRAMES_FLOW, COUNT, rd(dev, REG(frames_flow)));
    counters->frames_bad = GET(FRAMES_BAD, COUNT, rd(dev, REG(frames_bad)));
    counters->frames_mask = GET(FRAMES_MASK, COUNT, rd(dev, REG(frames_mask)));
}

void ridgeflow_read_ego_motion(ridgeflow_dev *dev, ridgeflow_ego_motion *ego)
{
    ego->rho = to_signed(GET(YAW, RHO, rd(dev, REG(yaw))));
    ego->k = to_signed(GET(TRANSLATION, K, rd(dev, REG(translation))));
}

uint32_t ridgeflow_flow_clamped(ridgeflow_dev *dev)
{
    return GET(FLOW_CLAMPED, COUNT, rd(dev, REG(flow_clamped)));
}
