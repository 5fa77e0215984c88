/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#ifndef INCLUDED_BISTATIC_CAF_DETECTOR_H
#define INCLUDED_BISTATIC_CAF_DETECTOR_H

#include <gnuradio/bistatic/api.h>
#include <gnuradio/block.h>

namespace gr {
  namespace bistatic {

    /*!
     * \brief <+description of block+>
     * \ingroup bistatic
     *
     */
    class BISTATIC_API caf_detector : virtual public gr::block
    {
     public:
      typedef std::shared_ptr<caf_detector> sptr;

      /*!
       * \brief Return a shared_ptr to a new instance of bistatic::caf_detector.
       *
       * To avoid accidental use of raw pointers, bistatic::caf_detector's
       * constructor is in a private implementation
       * class. bistatic::caf_detector::make is the public interface for
       * creating new instances.
       */
      static sptr make();
    };

  } // namespace bistatic
} // namespace gr

#endif /* INCLUDED_BISTATIC_CAF_DETECTOR_H */
