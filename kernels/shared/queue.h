/* queue.h: pushing work items onto global queues (index array + uint counter).
 *
 * One global atomic per work-item makes the two cores fight over the counter's cache line;
 * queue_push2 reserves the slots of a whole work-group with one global atomic_add per queue.
 * Rule: every work-item of the group must call it (it has barriers), also those with nothing
 * to push; so kernels using it must not return early. Slot order inside a group is not
 * defined: consumers must not depend on queue order (the integrators don't). */
#ifndef WL_QUEUE_H
#define WL_QUEUE_H

/* want_a/want_b: whether this item pushes onto queue a / b. Writes the reserved slots. */
static inline void queue_push2(__global uint *count_a, __global uint *count_b, int want_a,
                               int want_b, __local uint *scratch, uint *slot_a, uint *slot_b) {
  uint lid = get_local_id(0);
  if (lid == 0) { scratch[0] = 0u; scratch[1] = 0u; }
  barrier(CLK_LOCAL_MEM_FENCE);
  uint la = want_a ? atomic_inc(&scratch[0]) : 0u;
  uint lb = want_b ? atomic_inc(&scratch[1]) : 0u;
  barrier(CLK_LOCAL_MEM_FENCE);
  if (lid == 0) {
    scratch[2] = scratch[0] ? atomic_add(count_a, scratch[0]) : 0u;
    scratch[3] = scratch[1] ? atomic_add(count_b, scratch[1]) : 0u;
  }
  barrier(CLK_LOCAL_MEM_FENCE);
  *slot_a = scratch[2] + la;
  *slot_b = scratch[3] + lb;
}
#endif
