/* A small driver for the ridgeflow sensor's AXI4-Lite registers.
 *
 * The register offsets and bit fields come from ridgeflow_regs.h, which PeakRDL
 * generates from the SystemRDL source (hdl/sensor/registers.rdl):
 *
 *     ridgeflow package --out DIR        (writes DIR/sw/ridgeflow_regs.h)
 *     gcc -std=c11 -Wall -Wextra -Werror -I DIR/sw -c sw/ridgeflow_driver.c
 *
 * The driver reaches the registers through two functions (read and write one
 * 32-bit register at a byte offset), so that it runs the same on a processor
 * with the core memory-mapped (ridgeflow_bind_mmio) and in a test bench or a
 * user-space program with its own bus access (ridgeflow_bind).
 *
 * Typical use:
 *
 *     ridgeflow_dev dev;
 *     ridgeflow_bind_mmio(&dev, (volatile void *)0x43C00000);
 *     if (ridgeflow_init(&dev) != RIDGEFLOW_OK) ...        id check, stopped, cleared
 *     ridgeflow_set_store_base(&dev, 0x10000000);          frame stores in m_axi space
 *     ridgeflow_set_frame_size(&dev, 640, 480);
 *     ridgeflow_enable_interrupts(&dev, RIDGEFLOW__IRQ_ENABLE__FLOW_DONE_bm);
 *     ridgeflow_start(&dev);
 *     ... frames; in the irq handler: uint32_t ev = ridgeflow_take_interrupts(&dev);
 *     uint32_t flags = ridgeflow_status(&dev);             sticky error flags
 *     ridgeflow_clear_status(&dev, flags);
 *     ridgeflow_counters c; ridgeflow_read_counters(&dev, &c);
 *     ridgeflow_ego_motion e; ridgeflow_read_ego_motion(&dev, &e);
 */
#ifndef RIDGEFLOW_DRIVER_H
#define RIDGEFLOW_DRIVER_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define RIDGEFLOW_OK 0
/* The id register does not read 'RFLW': no ridgeflow sensor at that address. */
#define RIDGEFLOW_ERR_ID (-1)
/* A frame size of 0 or beyond the core's elaboration maxima. */
#define RIDGEFLOW_ERR_SIZE (-2)
/* A frame-store base address that is not 4 KB aligned. */
#define RIDGEFLOW_ERR_ALIGN (-3)

typedef uint32_t (*ridgeflow_read_fn)(void *ctx, uint32_t offset);
typedef void (*ridgeflow_write_fn)(void *ctx, uint32_t offset, uint32_t value);

typedef struct {
    ridgeflow_read_fn read32;    /* read the 32-bit register at byte offset */
    ridgeflow_write_fn write32;  /* write it */
    void *ctx;                   /* passed to both */
    uint32_t max_width;          /* the core's maxima, read by ridgeflow_init */
    uint32_t max_height;
} ridgeflow_dev;

/* Frame counters (each wraps at 2^32). */
typedef struct {
    uint32_t frames_in;          /* frames started by the input guard */
    uint32_t frames_flow;        /* flow frames sent */
    uint32_t frames_bad;         /* frames the guard marked bad */
    uint32_t frames_mask;        /* obstacle masks sent */
} ridgeflow_counters;

/* The last frame's ego-motion estimate, 0 until known:
 *   yaw   = -rho * focal_px / 2^28 rad/frame (positive: turning right)
 *   speed =  k * focal_px * camera_height_m / 2^24 m/frame */
typedef struct {
    int32_t rho;
    int32_t k;
} ridgeflow_ego_motion;

/* Register access through read/write functions. */
void ridgeflow_bind(ridgeflow_dev *dev, ridgeflow_read_fn read32, ridgeflow_write_fn write32,
                    void *ctx);
/* Register access to a memory-mapped core at base (its s_axi_ctrl address). */
void ridgeflow_bind_mmio(ridgeflow_dev *dev, volatile void *base);

/* Check the id, read the maxima, stop the sensor (enable = 0: the video input is
 * accepted and dropped) and clear every sticky flag. */
int ridgeflow_init(ridgeflow_dev *dev);
/* The frame stores' region in m_axi space starts at base (4 KB aligned; the stores
 * take it at their next start of frame: set it before the first frame). */
int ridgeflow_set_store_base(ridgeflow_dev *dev, uint32_t base);
/* The frame size the input guard enforces from the next start of frame on. */
int ridgeflow_set_frame_size(ridgeflow_dev *dev, uint32_t width, uint32_t height);
/* enable = 1: the sensor processes frames from the next start of frame on. */
void ridgeflow_start(ridgeflow_dev *dev);
/* enable = 0. */
void ridgeflow_stop(ridgeflow_dev *dev);
/* The events that drive the irq output (RIDGEFLOW__IRQ_ENABLE__*_bm: flow_done,
 * mask_done, error); 0 disables the interrupt. */
void ridgeflow_enable_interrupts(ridgeflow_dev *dev, uint32_t events);
/* For an interrupt handler: the pending events (RIDGEFLOW__IRQ_STATUS__*_bm), cleared
 * (irq goes low unless another enabled event comes). */
uint32_t ridgeflow_take_interrupts(ridgeflow_dev *dev);
/* The sticky error flags (RIDGEFLOW__STATUS__*_bm of ridgeflow_regs.h). */
uint32_t ridgeflow_status(ridgeflow_dev *dev);
/* Clear the flags given (write 1s). */
void ridgeflow_clear_status(ridgeflow_dev *dev, uint32_t flags);
void ridgeflow_read_counters(ridgeflow_dev *dev, ridgeflow_counters *counters);
void ridgeflow_read_ego_motion(ridgeflow_dev *dev, ridgeflow_ego_motion *ego);
/* The range guard: pixels of the last flow frame whose flow the core clamped (its raw
 * flow left -8..7 px/frame); more than 4 % of width x height means motion beyond what
 * the sensor measures (smaller frames or a higher frame rate bring it back). */
uint32_t ridgeflow_flow_clamped(ridgeflow_dev *dev);

/* The fields of one m_axis_flow word (TDATA, 40 bits, in a uint64_t): u and v signed,
 * value / 256 px per frame (paper); valid; clamped (the range guard); confidence 0..15
 * (a log2 scale of the structure tensor's smallest eigenvalue, 0 where not valid). */
#define RIDGEFLOW_FLOW_U(w) ((int16_t)(uint16_t)((uint64_t)(w) & 0xFFFFu))
#define RIDGEFLOW_FLOW_V(w) ((int16_t)(uint16_t)(((uint64_t)(w) >> 16) & 0xFFFFu))
#define RIDGEFLOW_FLOW_VALID(w) ((unsigned)(((uint64_t)(w) >> 32) & 0x1u))
#define RIDGEFLOW_FLOW_CLAMPED(w) ((unsigned)(((uint64_t)(w) >> 33) & 0x1u))
#define RIDGEFLOW_FLOW_CONFIDENCE(w) ((unsigned)(((uint64_t)(w) >> 34) & 0xFu))

#ifdef __cplusplus
}
#endif

#endif /* RIDGEFLOW_DRIVER_H */
