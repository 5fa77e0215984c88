/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#ifndef INCLUDED_BISTATIC_CAF_DETECTOR_IMPL_H
#define INCLUDED_BISTATIC_CAF_DETECTOR_IMPL_H

#include <gnuradio/bistatic/caf_detector.h>

namespace gr {
  namespace bistatic {

    class caf_detector_impl : public caf_detector
    {
     private:
      // Nothing to declare in this block.

     public:
      caf_detector_impl();
      ~caf_detector_impl();

      // Where all the action really happens
      void forecast (int noutput_items, gr_vector_int &ninput_items_required);

      int general_work(int noutput_items,
           gr_vector_int &ninput_items,
           gr_vector_const_void_star &input_items,
           gr_vector_void_star &output_items);

    };

  } // namespace bistatic
} // namespace gr

#endif /* INCLUDED_BISTATIC_CAF_DETECTOR_IMPL_H */
