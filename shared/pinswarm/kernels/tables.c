/* Freshest-state tables (pinswarm.components.state_table, eq 14's hop delays as message passing). */
#include "common.h"

/* Merge every (recipient, entry) pair of a batch whose recipient slot is ok: the table row of the
 * recipient (row_of[recipient], allocated by the caller) keeps, per column (the entry's agent within its
 * swarm of block agents), the entry with the larger stamp. Entries with equal stamps carry equal values
 * (an entry is a pure function of (agent, stamp)), so the order of the pairs does not matter. */
void pk_merge_tables(int64_t n_msgs, const int64_t *recipient_start, const int64_t *recipients,
                     const uint8_t *ok, const int64_t *entry_start, const int64_t *ids, const int64_t *stamps,
                     const double *q, const double *p, const int64_t *row_of, int64_t block,
                     int64_t *table_stamp, double *table_q, double *table_p) {
    for (int64_t m = 0; m < n_msgs; m++) {
        for (int64_t s = recipient_start[m]; s < recipient_start[m + 1]; s++) {
            if (!ok[s]) continue;
            const int64_t row = row_of[recipients[s]];
            for (int64_t e = entry_start[m]; e < entry_start[m + 1]; e++) {
                const int64_t cell = row * block + ids[e] % block;
                if (stamps[e] <= table_stamp[cell]) continue;
                table_stamp[cell] = stamps[e];
                table_q[2 * cell] = q[2 * e];
                table_q[2 * cell + 1] = q[2 * e + 1];
                table_p[2 * cell] = p[2 * e];
                table_p[2 * cell + 1] = p[2 * e + 1];
            }
        }
    }
}
