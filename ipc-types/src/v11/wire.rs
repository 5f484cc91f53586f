//! What a payload holds where its reader must check the bytes before believing them
//! (docs/rules.md, "Bad input and security"). Any process of the domain can write any bytes into
//! shared memory, and a Rust `enum` or `bool` holding a value it does not know is undefined
//! behaviour. So a payload holds integers: a [`Tag`] where it means one of an enum's values, a
//! [`Flag`] for yes or no, a [`List`] for a list of bounded length. Every bit pattern of each is a
//! valid value; what it means is read through a method that says when it means nothing, and the
//! typed channels (`runtime::channel`) drop a sample whose tags or flags mean nothing
//! ([`Checked`]) with a line in the log.

use std::marker::PhantomData;

use iceoryx2::prelude::ZeroCopySend;

/// An enum a payload carries as a [`Tag`]: each value's number is its place in `ALL`.
pub trait WireEnum: Copy + PartialEq + std::fmt::Debug + ZeroCopySend + 'static {
    /// The enum's name, for messages.
    const NAME: &'static str;
    /// Every value, in declaration order (its number on the wire is its index).
    const ALL: &'static [Self];

    /// Its number: its index in `ALL`.
    fn tag(self) -> u32;

    fn from_tag(tag: u32) -> Option<Self> {
        Self::ALL.get(tag as usize).copied()
    }
}

/// Defines an enum a payload carries as a [`Tag`], and its [`WireEnum`] impl: the values are
/// written once, in declaration order, which is their order on the wire.
#[macro_export]
macro_rules! wire_enum {
    ($(#[$m:meta])* $vis:vis enum $t:ident { $($(#[$vm:meta])* $v:ident),+ $(,)? }) => {
        $(#[$m])*
        $vis enum $t {
            $($(#[$vm])* $v),+
        }

        impl $crate::wire::WireEnum for $t {
            const NAME: &'static str = stringify!($t);
            const ALL: &'static [Self] = &[$($t::$v),+];

            fn tag(self) -> u32 {
                // Fieldless, in declaration order: the discriminant is the index in `ALL`.
                self as u32
            }
        }
    };
}

/// A tag or flag that means nothing: the enum (or `flag`) and the number found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Unknown {
    pub what: &'static str,
    pub value: u32,
}

impl std::fmt::Display for Unknown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "no {} has the number {}", self.what, self.value)
    }
}

impl std::error::Error for Unknown {}

/// One of `E`'s values as its number.
#[derive(ZeroCopySend)]
#[repr(C)]
pub struct Tag<E: ZeroCopySend>(u32, PhantomData<E>);

impl<E: WireEnum> Tag<E> {
    /// The value, or what the bytes are when they name none.
    pub fn get(self) -> Result<E, Unknown> {
        E::from_tag(self.0).ok_or(Unknown {
            what: E::NAME,
            value: self.0,
        })
    }

    /// The value of a tag in a payload the channel checked on receipt ([`Checked`]); one that
    /// names none (never in a checked payload) reads as the enum's first value.
    pub fn known(self) -> E {
        self.get().unwrap_or(E::ALL[0])
    }

    /// The number itself: what a test writes to play a hostile process.
    pub const fn from_raw(n: u32) -> Self {
        Self(n, PhantomData)
    }

    pub const fn raw(self) -> u32 {
        self.0
    }
}

impl<E: WireEnum> From<E> for Tag<E> {
    fn from(e: E) -> Self {
        Self(e.tag(), PhantomData)
    }
}

impl<E: ZeroCopySend + Copy> Clone for Tag<E> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<E: ZeroCopySend + Copy> Copy for Tag<E> {}

impl<E: ZeroCopySend> PartialEq for Tag<E> {
    fn eq(&self, other: &Self) -> bool {
        self.0 == other.0
    }
}

impl<E: ZeroCopySend> Eq for Tag<E> {}

impl<E: WireEnum> PartialEq<E> for Tag<E> {
    fn eq(&self, other: &E) -> bool {
        self.0 == other.tag()
    }
}

impl<E: WireEnum + Default> Default for Tag<E> {
    fn default() -> Self {
        E::default().into()
    }
}

impl<E: WireEnum> std::fmt::Debug for Tag<E> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.get() {
            Ok(e) => e.fmt(f),
            Err(u) => write!(f, "{}#{}", u.what, u.value),
        }
    }
}

/// Yes or no as a byte: 0 no, 1 yes, anything else nothing.
#[derive(Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[repr(C)]
pub struct Flag(u8);

impl Flag {
    pub const YES: Self = Self(1);
    pub const NO: Self = Self(0);

    pub fn get(self) -> Result<bool, Unknown> {
        match self.0 {
            0 => Ok(false),
            1 => Ok(true),
            n => Err(Unknown {
                what: "flag",
                value: n.into(),
            }),
        }
    }

    /// The flag of a payload the channel checked on receipt; one that is neither reads as no.
    pub fn known(self) -> bool {
        self.0 == 1
    }

    pub const fn from_raw(n: u8) -> Self {
        Self(n)
    }

    /// `bool::then` of a checked flag.
    pub fn then<T>(self, f: impl FnOnce() -> T) -> Option<T> {
        self.known().then(f)
    }

    /// `bool::then_some` of a checked flag.
    pub fn then_some<T>(self, t: T) -> Option<T> {
        self.known().then_some(t)
    }
}

impl From<bool> for Flag {
    fn from(b: bool) -> Self {
        Self(b.into())
    }
}

impl std::ops::Not for Flag {
    type Output = bool;
    /// The negation of a checked flag (so `assert!(flag)` reads as it would for a `bool`).
    fn not(self) -> bool {
        !self.known()
    }
}

impl PartialEq<bool> for Flag {
    fn eq(&self, other: &bool) -> bool {
        self.0 == u8::from(*other)
    }
}

impl std::fmt::Debug for Flag {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.get() {
            Ok(b) => b.fmt(f),
            Err(u) => write!(f, "flag#{}", u.value),
        }
    }
}

/// The list is full: what did not fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Full;

/// Up to `N` values of `T` and how many there are. A length past `N` (hostile bytes) reads as
/// `N`: the list never reaches outside itself.
#[derive(Clone, Copy, ZeroCopySend)]
#[repr(C)]
pub struct List<T: Copy + ZeroCopySend, const N: usize> {
    len: u32,
    items: [T; N],
}

impl<T: Copy + Default + ZeroCopySend, const N: usize> Default for List<T, N> {
    fn default() -> Self {
        Self {
            len: 0,
            items: [T::default(); N],
        }
    }
}

impl<T: Copy + ZeroCopySend, const N: usize> List<T, N> {
    pub const CAPACITY: usize = N;

    pub fn push(&mut self, value: T) -> Result<(), Full> {
        let n = self.len();
        if n >= N {
            return Err(Full);
        }
        self.items[n] = value;
        self.len = n as u32 + 1;
        Ok(())
    }

    pub fn as_slice(&self) -> &[T] {
        &self.items[..self.len()]
    }

    pub fn len(&self) -> usize {
        (self.len as usize).min(N)
    }

    pub fn capacity(&self) -> usize {
        N
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn iter(&self) -> std::slice::Iter<'_, T> {
        self.as_slice().iter()
    }

    /// Whether the length is one the list can hold (a payload's check on receipt).
    pub fn length_ok(&self) -> bool {
        self.len as usize <= N
    }

    /// Sets the length word itself: what a test writes to play a hostile process.
    pub fn set_raw_len(&mut self, len: u32) {
        self.len = len;
    }
}

impl<T: Copy + ZeroCopySend, const N: usize> std::ops::Deref for List<T, N> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        self.as_slice()
    }
}

impl<T: Copy + ZeroCopySend + PartialEq, const N: usize> PartialEq for List<T, N> {
    fn eq(&self, other: &Self) -> bool {
        self.as_slice() == other.as_slice()
    }
}

impl<T: Copy + ZeroCopySend + std::fmt::Debug, const N: usize> std::fmt::Debug for List<T, N> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.as_slice()).finish()
    }
}

/// What a received payload must hold to be believed: every tag a value of its enum, every flag
/// yes or no, every list within its capacity. The typed channels drop what fails, with a line in
/// the log. A payload with none of these checks nothing.
pub trait Checked {
    /// Whether there is nothing to check (a slice of such elements is not walked: a picture's
    /// bytes cost nothing to receive).
    const TRIVIAL: bool = true;

    fn check(&self) -> Result<(), Unknown> {
        Ok(())
    }
}

impl Checked for u8 {}
impl Checked for u64 {}

/// Helpers for [`Checked`] impls.
pub fn tag<E: WireEnum>(t: Tag<E>) -> Result<(), Unknown> {
    t.get().map(|_| ())
}

pub fn flag(f: Flag) -> Result<(), Unknown> {
    f.get().map(|_| ())
}

pub fn list<T: Copy + ZeroCopySend, const N: usize>(l: &List<T, N>) -> Result<(), Unknown> {
    if l.length_ok() {
        Ok(())
    } else {
        Err(Unknown {
            what: "list length",
            value: l.len,
        })
    }
}

/// Implements [`Checked`] for payloads from the checks of their fields: `tag` fields, `flag`
/// fields, `list` fields, and fields that are themselves [`Checked`] (`nested`).
#[macro_export]
macro_rules! checked {
    ($t:ty $(; tag $($tg:ident).+)* $(; flag $($fl:ident).+)* $(; list $($li:ident).+)* $(; nested $($ne:ident).+)*) => {
        impl $crate::wire::Checked for $t {
            const TRIVIAL: bool = false;

            fn check(&self) -> Result<(), $crate::wire::Unknown> {
                $( $crate::wire::tag(self.$($tg).+)?; )*
                $( $crate::wire::flag(self.$($fl).+)?; )*
                $( $crate::wire::list(&self.$($li).+)?; )*
                $( $crate::wire::Checked::check(&self.$($ne).+)?; )*
                Ok(())
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    crate::wire_enum! {
        #[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
        #[repr(C)]
        enum Colour {
            #[default]
            Red,
            Green,
        }
    }

    #[test]
    fn a_tag_reads_its_value_or_says_it_names_none() {
        let t: Tag<Colour> = Colour::Green.into();
        assert_eq!((t.raw(), t.get()), (1, Ok(Colour::Green)));
        assert!(t == Colour::Green);
        let hostile = Tag::<Colour>::from_raw(7);
        assert_eq!(
            hostile.get(),
            Err(Unknown {
                what: "Colour",
                value: 7
            })
        );
        assert_eq!(format!("{hostile:?}"), "Colour#7");
    }

    #[test]
    fn a_flag_is_yes_no_or_nothing() {
        assert_eq!(Flag::from(true).get(), Ok(true));
        assert_eq!(Flag::default().get(), Ok(false));
        assert!(Flag::from_raw(2).get().is_err());
        assert!(!Flag::from_raw(2).known());
    }

    #[test]
    fn a_list_never_reaches_outside_itself() {
        let mut l: List<u64, 2> = List::default();
        assert_eq!(
            (l.push(1), l.push(2), l.push(3)),
            (Ok(()), Ok(()), Err(Full))
        );
        assert_eq!(l.as_slice(), &[1, 2]);
        l.set_raw_len(u32::MAX);
        assert_eq!(
            l.as_slice(),
            &[1, 2],
            "a hostile length reads as the capacity"
        );
        assert!(list(&l).is_err());
    }
}
