/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#ifndef INCLUDED_BISTATIC_MULTICIT_CANCELLER_H
#define INCLUDED_BISTATIC_MULTICIT_CANCELLER_H

#include <gnuradio/bistatic/api.h>
#include <gnuradio/block.h>

namespace gr {
  namespace bistatic {

    /*!
     * \brief <+description of block+>
     * \ingroup bistatic
     *
     */
    class BISTATIC_API multicit_canceller : virtual public gr::block
    {
     public:
      typedef std::shared_ptr<multicit_canceller> sptr;

      /*!
       * \brief Return a shared_ptr to a new instance of bistatic::multicit_canceller.
       *
       * To avoid accidental use of raw pointers, bistatic::multicit_canceller's
       * constructor is in a private implementation
       * class. bistatic::multicit_canceller::make is the public interface for
       * creating new instances.
       */
      static sptr make();
    };

  } // namespace bistatic
} // namespace gr

#endif /* INCLUDED_BISTATIC_MULTICIT_CANCELLER_H */
