/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#ifndef INCLUDED_BISTATIC_MULTICIT_CANCELLER_IMPL_H
#define INCLUDED_BISTATIC_MULTICIT_CANCELLER_IMPL_H

#include <gnuradio/bistatic/multicit_canceller.h>

namespace gr {
  namespace bistatic {

    class multicit_canceller_impl : public multicit_canceller
    {
     private:
      // Nothing to declare in this block.

     public:
      multicit_canceller_impl();
      ~multicit_canceller_impl();

      // Where all the action really happens
      void forecast (int noutput_items, gr_vector_int &ninput_items_required);

      int general_work(int noutput_items,
           gr_vector_int &ninput_items,
           gr_vector_const_void_star &input_items,
           gr_vector_void_star &output_items);

    };

  } // namespace bistatic
} // namespace gr

#endif /* INCLUDED_BISTATIC_MULTICIT_CANCELLER_IMPL_H */
